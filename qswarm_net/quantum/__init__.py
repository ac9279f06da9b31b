"""Density-matrix math for swarms: states from positions, the swarm density, partial
trace, distances, Lindblad dynamics and evolution estimation. Pure numpy, complex128,
vectorised over robots. Conventions and the paper's errata: docs/quantum.md.
"""

from __future__ import annotations

from qswarm_net.quantum._blas import limit_blas_threads
from qswarm_net.quantum._density import (
    DEFAULT_TENSOR_MAX_BYTES,
    density_matrix,
    swarm_density,
    swarm_weights,
    tensor_swarm,
)
from qswarm_net.quantum._distances import fidelities, fidelity, psd_sqrt, trace_distance
from qswarm_net.quantum._dynamics import (
    MAX_LINDBLAD_DIM,
    evolve_lindblad,
    evolve_unitary,
    lindblad_rhs,
    liouvillian,
)
from qswarm_net.quantum._estimation import (
    ESTIMATION_METHODS,
    EvolutionEstimate,
    estimate_evolution,
)
from qswarm_net.quantum._measures import purity, von_neumann_entropy
from qswarm_net.quantum._mixing import dephasing_jumps, mix_states
from qswarm_net.quantum._partial import marginal, partial_trace, qubit_marginals
from qswarm_net.quantum._states import (
    DEFAULT_ENCODING,
    ENCODINGS,
    Encoding,
    Position,
    encoding_dim,
    get_encoding,
    position_from_state,
    state_from_position,
)
from qswarm_net.quantum._validate import DEFAULT_ATOL, normalized_states, validate_density

__all__ = [
    "DEFAULT_ATOL",
    "DEFAULT_ENCODING",
    "DEFAULT_TENSOR_MAX_BYTES",
    "ENCODINGS",
    "ESTIMATION_METHODS",
    "MAX_LINDBLAD_DIM",
    "Encoding",
    "EvolutionEstimate",
    "Position",
    "density_matrix",
    "dephasing_jumps",
    "encoding_dim",
    "estimate_evolution",
    "evolve_lindblad",
    "evolve_unitary",
    "fidelities",
    "fidelity",
    "get_encoding",
    "limit_blas_threads",
    "lindblad_rhs",
    "liouvillian",
    "marginal",
    "mix_states",
    "normalized_states",
    "partial_trace",
    "position_from_state",
    "psd_sqrt",
    "purity",
    "qubit_marginals",
    "state_from_position",
    "swarm_density",
    "swarm_weights",
    "tensor_swarm",
    "trace_distance",
    "validate_density",
    "von_neumann_entropy",
]
