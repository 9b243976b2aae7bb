"""jaxbeam: differentiable free-vibration and control model of thin-walled composite wing beams.

Librescu–Song thin-walled beam theory as laid out in Yildiz (2015): materials → laminate (A, B, D,
shear) → closed single-cell section (a_ij, b_i) → extended-Galerkin M, K → eigen-analysis. Every step is
a pure JAX function over frozen pytrees: jit-compiled, vmappable over designs and differentiable.

Importing jaxbeam enables float64, guards against a CPU LAPACK deadlock, keeps BLAS to one thread and turns
on a persistent compilation cache (see :mod:`jaxbeam._config`) — without importing JAX. The public names
below are loaded on first use (PEP 562), all together, so that ``import jaxbeam`` and the command line's
``--help`` answer at once.
"""

# Sets the environment (JAX_ENABLE_X64, PJRT_NPROC, BLAS threads, the cache) before anything imports numpy or
# JAX; where JAX is already imported it applies the same with jax.config at once.
from jaxbeam import _config  # noqa: I001
from jaxbeam._lazy import LazyNamespace

# The old flat module paths (jaxbeam.closed_loop, jaxbeam.modes, …) are stubs that forward with a
# DeprecationWarning (jaxbeam._moved); they import no JAX. Importing them here puts them in sys.modules now: a
# later `from jaxbeam.modes import X` then finds the stub there and does not set the package attribute `modes`
# to the stub module, which would hide the function of that name. The attributes their import sets here are
# removed below where a public name of the same spelling (a function, or the module's new home) replaces them.
import jaxbeam.beam, jaxbeam.closed_loop, jaxbeam.control_design, jaxbeam.eigen, jaxbeam.examples  # noqa: E401,F401,I001
import jaxbeam.galerkin, jaxbeam.laminate, jaxbeam.lqr, jaxbeam.materials, jaxbeam.modes  # noqa: E401,F401,I001
import jaxbeam.piezo, jaxbeam.reduced, jaxbeam.response, jaxbeam.section, jaxbeam.timoshenko  # noqa: E401,F401,I001
import jaxbeam.validation, jaxbeam.cli_control, jaxbeam.cli_timoshenko, jaxbeam._toml  # noqa: E401,F401,I001

__version__ = "0.1.0"

__all__ = [
    "Design", "load_design", "example_design", "parse_design", "Parameter", "parameters",
    "Discretisation", "Structure", "assemble_structure",
    "ClosedLoop", "Gains", "gains",
    "LQRResult", "LQRWeights", "lqr_weights", "Response", "impulse_response", "StateSpace", "state_space",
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

#: module -> the names it gives the package, in import order (the order of the former eager imports)
_EXPORTS: dict[str, tuple[str, ...]] = {
    "jaxbeam.cases.examples": ("EXAMPLES", "box_beam_table_3_1", "diamond_wing", "uniform_laminate"),
    "jaxbeam.control.closed_loop": ("ClosedLoop", "Gains", "gains"),
    "jaxbeam.control.lqr": ("LQRResult", "LQRWeights", "lqr_weights"),
    "jaxbeam.control.response": ("Response", "impulse_response"),
    "jaxbeam.control.state_space": ("StateSpace", "state_space"),
    "jaxbeam.design.file": ("Design", "example_design", "load_design", "parse_design"),
    "jaxbeam.design.parameters": ("Parameter", "parameters"),
    "jaxbeam.dynamics.modes": ("Modes", "frequencies", "matrices", "modes"),
    "jaxbeam.dynamics.static": ("StaticResponse", "TipLoad", "static_response"),
    "jaxbeam.linalg": ("eigh_safe", "generalized_eigh"),
    "jaxbeam.structure.piezo": ("PiezoLayout", "default_layout", "piezo_layer", "piezo_layout"),
    "jaxbeam.structure.assembled": ("Structure", "assemble_structure"),
    "jaxbeam.structure.beam": ("Beam", "beam", "box_beam", "check_beam", "diamond_beam"),
    "jaxbeam.structure.discretisation": ("Discretisation",),
    "jaxbeam.structure.galerkin": ("MODELS", "assemble"),
    "jaxbeam.structure.laminate": ("Laminate", "LaminateStiffness", "hoop_free_stiffness", "laminate",
                                   "laminate_stiffness"),
    "jaxbeam.structure.materials": ("GRAPHITE_EPOXY_IMPERIAL", "GRAPHITE_EPOXY_TABLE_3_1", "MATERIALS",
                                    "Orthotropic", "get_material", "isotropic", "orthotropic"),
    "jaxbeam.structure.section": ("SectionProperties", "box_points", "diamond_points", "section_properties"),
}
#: package attributes that are the modules' new homes (``jaxbeam.closed_loop`` is jaxbeam.control.closed_loop)
_MODULES = {
    "timoshenko": "jaxbeam.cases.timoshenko",
    "closed_loop": "jaxbeam.control.closed_loop",
    "lqr": "jaxbeam.control.lqr",
    "reduced": "jaxbeam.control.reduced",
    "response": "jaxbeam.control.response",
    "control_tables": "jaxbeam.design.control_tables",
    "piezo": "jaxbeam.structure.piezo",
}
_LAZY = LazyNamespace(globals(), "jaxbeam", {"jaxbeam.cases.timoshenko": (), **_EXPORTS}, _MODULES,
                      before=_config.configure_jax)  # float64 again, in case it was switched off since import
for _name in _LAZY.names & set(globals()):  # stub modules set by the imports above (beam, modes, closed_loop, …)
    del globals()[_name]
del _name
_load_all = _LAZY.load
__getattr__ = _LAZY.getattr
__dir__ = _LAZY.dir
