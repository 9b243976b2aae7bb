"""jaxbeam: differentiable free-vibration and control model of thin-walled composite wing beams.

Librescu–Song thin-walled beam theory as laid out in Yildiz (2015): materials → laminate (A, B, D,
shear) → closed single-cell section (a_ij, b_i) → extended-Galerkin M, K → eigen-analysis. Every step is
a pure JAX function over frozen pytrees: jit-compiled, vmappable over designs and differentiable.

Importing jaxbeam enables float64 and guards against a CPU LAPACK deadlock (see :mod:`jaxbeam._config`).
"""

# Every module is imported here, outside any trace: a module first imported inside a jit trace would build
# its module-level constants (materials, piezo constants) as tracers of that trace.
from jaxbeam import _config  # noqa: F401,I001  (must run before anything touches JAX)
# The old flat module paths (jaxbeam.closed_loop, jaxbeam.modes, …) are stubs that forward with a
# DeprecationWarning (jaxbeam._moved). Importing them here, silently, puts them in sys.modules now, before the
# imports below bind the functions of the same names (beam, laminate, modes): a later `from jaxbeam.modes
# import X` then finds the stub in sys.modules and cannot rebind them.
import jaxbeam.beam, jaxbeam.closed_loop, jaxbeam.control_design, jaxbeam.eigen, jaxbeam.examples  # noqa: E401,E402,F401,I001
import jaxbeam.galerkin, jaxbeam.laminate, jaxbeam.lqr, jaxbeam.materials, jaxbeam.modes  # noqa: E401,E402,F401,I001
import jaxbeam.piezo, jaxbeam.reduced, jaxbeam.response, jaxbeam.section, jaxbeam.timoshenko  # noqa: E401,E402,F401,I001
import jaxbeam.validation, jaxbeam.cli_control, jaxbeam.cli_timoshenko, jaxbeam._toml  # noqa: E401,E402,F401,I001

from jaxbeam.cases import timoshenko  # noqa: F401,E402
from jaxbeam.cases.examples import EXAMPLES, box_beam_table_3_1, diamond_wing, uniform_laminate
from jaxbeam.control import closed_loop, lqr, reduced, response  # noqa: F401
from jaxbeam.control.closed_loop import ClosedLoop, Gains, gains
from jaxbeam.control.lqr import LQRResult, LQRWeights, lqr_weights
from jaxbeam.control.response import Response, impulse_response
from jaxbeam.design import control_tables  # noqa: F401
from jaxbeam.design.file import Design, example_design, load_design, parse_design
from jaxbeam.design.parameters import Parameter, parameters
from jaxbeam.dynamics.modes import Modes, frequencies, matrices, modes
from jaxbeam.dynamics.static import StaticResponse, TipLoad, static_response
from jaxbeam.linalg import eigh_safe, generalized_eigh
from jaxbeam.structure import piezo  # noqa: F401
from jaxbeam.structure.piezo import PiezoLayout, default_layout, piezo_layer, piezo_layout
from jaxbeam.structure.assembled import Structure, assemble_structure
from jaxbeam.structure.beam import Beam, beam, box_beam, check_beam, diamond_beam
from jaxbeam.structure.discretisation import Discretisation
from jaxbeam.structure.galerkin import MODELS, assemble
from jaxbeam.structure.laminate import Laminate, LaminateStiffness, hoop_free_stiffness, laminate, laminate_stiffness
from jaxbeam.structure.materials import (
    GRAPHITE_EPOXY_IMPERIAL,
    GRAPHITE_EPOXY_TABLE_3_1,
    MATERIALS,
    Orthotropic,
    get_material,
    isotropic,
    orthotropic,
)
from jaxbeam.structure.section import SectionProperties, box_points, diamond_points, section_properties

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
