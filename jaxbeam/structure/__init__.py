"""The structure layer: design → assembled structure, no time and no control law.

materials → laminate → section (a_ij, b_i) → beam → piezo plies and channels → Galerkin M, K →
:class:`~jaxbeam.structure.assembled.Structure` (with its static
:class:`~jaxbeam.structure.discretisation.Discretisation`).
"""

from jaxbeam.structure.assembled import Structure, assemble_structure, check_structure_inputs, structure_of

__all__ = ["Structure", "assemble_structure", "structure_of", "check_structure_inputs"]
