"""jaxbeam: differentiable free-vibration and control model of thin-walled composite wing beams.

Librescu–Song thin-walled beam theory as laid out in Yildiz (2015): materials → laminate (A, B, D,
shear) → closed single-cell section (a_ij, b_i) → extended-Galerkin M, K → eigen-analysis. Every step is
a pure JAX function over frozen pytrees: jit-compiled, vmappable over designs and differentiable.

Importing jaxbeam enables float64 and guards against a CPU LAPACK deadlock (see :mod:`jaxbeam._config`).
"""

# Every module is imported here, outside any trace: a module first imported inside a jit trace would build
# its module-level constants (materials, piezo constants) as tracers of that trace.
# jaxbeam.closed_loop and jaxbeam.lqr stay the modules; on an assembled Structure the analyses are its methods
# (s.closed_loop(g), s.lqr(w), …) or jaxbeam.modes / impulse_response / static_response.
from . import (  # noqa: E402,F401
    _config,  # noqa: F401  (must run before anything touches JAX)
    closed_loop,
    control_design,
    lqr,
    piezo,
    response,
    timoshenko,
)
from .beam import Beam, beam, box_beam, check_beam, diamond_beam
from .closed_loop import ClosedLoop, Gains, gains
from .design import Design, example_design, load_design, parse_design
from .discretisation import Discretisation
from .eigen import eigh_safe, generalized_eigh
from .examples import EXAMPLES, box_beam_table_3_1, diamond_wing, uniform_laminate
from .galerkin import MODELS, assemble
from .laminate import Laminate, LaminateStiffness, hoop_free_stiffness, laminate, laminate_stiffness
from .lqr import LQRResult, LQRWeights, lqr_weights
from .materials import (
    GRAPHITE_EPOXY_IMPERIAL,
    GRAPHITE_EPOXY_TABLE_3_1,
    MATERIALS,
    Orthotropic,
    get_material,
    isotropic,
    orthotropic,
)
from .modes import Modes, frequencies, matrices, modes
from .parametrisation import Parameter, parameters
from .piezo import PiezoLayout, default_layout, piezo_layer, piezo_layout
from .response import Response, impulse_response
from .section import SectionProperties, box_points, diamond_points, section_properties
from .static import StaticResponse, TipLoad, static_response
from .structure import Structure, assemble_structure

__version__ = "0.1.0"

__all__ = [
    "Design", "load_design", "example_design", "parse_design", "Parameter", "parameters",
    "Discretisation", "Structure", "assemble_structure",
    "ClosedLoop", "Gains", "gains",
    "LQRResult", "LQRWeights", "lqr_weights", "Response", "impulse_response",
    "StaticResponse", "TipLoad", "static_response",
    "PiezoLayout", "default_layout", "piezo_layer", "piezo_layout",
    "Beam", "beam", "box_beam", "diamond_beam", "check_beam",
    "eigh_safe", "generalized_eigh",
    "EXAMPLES", "box_beam_table_3_1", "diamond_wing", "uniform_laminate",
    "MODELS", "assemble",
    "Laminate", "LaminateStiffness", "laminate", "laminate_stiffness", "hoop_free_stiffness",
    "Orthotropic", "orthotropic", "isotropic", "get_material", "MATERIALS",
    "GRAPHITE_EPOXY_TABLE_3_1", "GRAPHITE_EPOXY_IMPERIAL",
    "Modes", "modes", "frequencies", "matrices",
    "SectionProperties", "section_properties", "box_points", "diamond_points",
]
