"""Gateway mode's arithmetic: a site's sums over its reports (`site_sums`, what a gateway
sends as a PartialDensity) and the coordinator's sum of the partials of a round
(`PartialSum`), which gives rho_swarm, the score and the target cloud as the coordinator
computes them from the reports themselves (docs/distributed.md).

A report weighs 1 and its state is normalised, as `swarm_density` weighs them; the sums are
float64, so the sum of the partials equals the flat mean to rounding (about 1e-16)."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coordinator.scoring import distances_to, position_states
from protocol import Encoding, PartialDensity, complex_bytes, gateway_id, site_of
from qswarm_net.quantum import fidelities
from qswarm_net.strategies import local_gamma

__all__ = ["PARTIAL_REFUSED", "PartialSum", "SiteSums", "gamma_sum", "partial_message", "site_of",
           "site_sums"]

PARTIAL_REFUSED: tuple[str, ...] = (
    "partial_stale", "partial_duplicate", "partial_sender", "partial_site",
    "partial_encoding", "partial_overlap",
)
"""The coordinator's counters of PartialDensity frames it refused, by reason: another
round's, a second one of a site in a round, a sender that is not the key's, a site beyond
`gateways` or not its sender's own (gateway `gateway_id(site)` speaks for `site` alone, so
a gateway's valid tag on another site's partial is refused), another encoding, reporters
that another partial of the round already covers."""


def _sum_states(psis: NDArray[np.complex128], d: int) -> NDArray[np.complex128]:
    """sum_i |psi_i><psi_i| / <psi_i|psi_i> of (N, d) states, (d, d)."""
    if not psis.shape[0]:
        return np.zeros((d, d), dtype=np.complex128)
    norms2 = np.einsum("ij,ij->i", psis.real, psis.real) + np.einsum("ij,ij->i", psis.imag,
                                                                      psis.imag)
    scaled = psis.conj() / norms2[:, None]
    return psis.T @ scaled


@dataclass(frozen=True, slots=True)
class SiteSums:
    """A site's sums over its fresh reports of one round (the body of its PartialDensity)."""

    rho_sum: NDArray[np.complex128]
    weight: float
    sighted: float
    sighted_x: float
    sighted_y: float
    score_sum: NDArray[np.complex128]
    metres_sum: float


def site_sums(encoding: Encoding, psis: ArrayLike, xy: ArrayLike, proximity: ArrayLike, *,
              arena: tuple[float, float], target: tuple[float, float],
              sighting: float) -> SiteSums:
    """The sums of N reports: states (N, d), positions (N, 2), m, proximities (N,).

    sighted, sighted_x, sighted_y: sum s_i, sum s_i x_i, sum s_i y_i over the reports with
    s_i >= `sighting` (`coordinator.target.estimate_target`'s sums); score_sum and
    metres_sum: the position-encoded states and the distances to `target`, m
    (`coordinator.scoring`)."""
    d = encoding.dim
    psi = np.asarray(psis, dtype=np.complex128).reshape(-1, d)
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    s = np.asarray(proximity, dtype=np.float64).reshape(-1)
    w = np.where(s >= sighting, s, 0.0)
    score = position_states(encoding, p, s, arena) if p.shape[0] else psi[:0]
    return SiteSums(
        rho_sum=_sum_states(psi, d), weight=float(psi.shape[0]), sighted=float(w.sum()),
        sighted_x=float(w @ p[:, 0]), sighted_y=float(w @ p[:, 1]),
        score_sum=_sum_states(score, d), metres_sum=float(distances_to(p, target).sum()),
    )


def gamma_sum(psis: ArrayLike, target_psi: NDArray[np.complex128], distance: float,
              rule: tuple[float, float, float]) -> float:
    """sum_i gamma_i of reports psis (N, d) in a round of trace distance `distance`, with the
    strategy's rule (gamma_min, kappa, gamma_max): the numerator of the model rate."""
    psi = np.asarray(psis, dtype=np.complex128)
    if not psi.shape[0]:
        return 0.0
    gammas = np.clip(local_gamma(fidelities(psi, target_psi), distance, *rule), 0.0, 1.0)
    return float(gammas.sum())


class PartialSum:
    """The coordinator's sum of one round's partials from `sites` gateways.

    `take` checks a PartialDensity (round, site, sender, encoding, overlap) and adds it;
    refused ones are counted in `counters` by PARTIAL_REFUSED reason. The sums are read
    when the round closes."""

    def __init__(self, sites: int, encoding: Encoding) -> None:
        self.sites = sites
        self.encoding = encoding
        self.counters: Counter[str] = Counter()
        self.round_k = -1
        self._seen: set[int] = set()
        self._d = encoding.dim
        self.start_round(-1)

    def start_round(self, k: int) -> None:
        """Begin summing round k's partials (the last round's are dropped)."""
        d = self._d
        self.round_k = k
        self._seen.clear()
        self.partials = 0
        self.rho_sum = np.zeros((d, d), dtype=np.complex128)
        self.score_sum = np.zeros((d, d), dtype=np.complex128)
        self.weight = self.sighted = self.sighted_x = self.sighted_y = self.metres = 0.0
        self.gammas = 0.0
        self.gamma_count = 0

    def check(self, m: PartialDensity, sender: int, key: str, *, collecting: bool) -> str | None:
        """The PARTIAL_REFUSED reason `m` is refused for, or None."""
        if not key.endswith(f"/{sender}"):
            return "partial_sender"
        if m.site >= self.sites or sender != gateway_id(m.site):
            return "partial_site"
        if m.encoding is not self.encoding:
            return "partial_encoding"
        if not collecting or m.round != self.round_k:
            return "partial_stale"
        if m.site in self._seen:
            return "partial_duplicate"
        return None

    def add(self, m: PartialDensity) -> None:
        """Add a partial that `check` let through."""
        self._seen.add(m.site)
        self.partials += 1
        self.rho_sum += m.matrix("rho_sum")
        self.score_sum += m.matrix("score_sum")
        self.weight += m.weight
        self.sighted += m.sighted
        self.sighted_x += m.sighted_x
        self.sighted_y += m.sighted_y
        self.metres += m.metres_sum
        if m.gamma_count and m.rate_round + 1 == self.round_k:
            self.gammas += m.gamma_sum
            self.gamma_count += m.gamma_count

    def refuse(self, reason: str) -> None:
        self.counters[reason] += 1

    def rho(self) -> NDArray[np.complex128] | None:
        """rho_swarm of the round's reports (None without one), hermitised."""
        if self.weight <= 0:
            return None
        rho = self.rho_sum / self.weight
        return (rho + rho.conj().T) * 0.5

    def score_rho(self) -> NDArray[np.complex128] | None:
        """The position-encoded swarm state of the round's reports (None without one)."""
        if self.weight <= 0:
            return None
        rho = self.score_sum / self.weight
        return (rho + rho.conj().T) * 0.5

    def cloud_centre(self, prior: tuple[float, float], prior_weight: float
                     ) -> tuple[float, float]:
        """`estimate_target` from the sums: (prior_weight prior + sum s_i p_i) /
        (prior_weight + sum s_i)."""
        total = prior_weight + self.sighted
        if total <= 0.0:
            return float(prior[0]), float(prior[1])
        return ((prior_weight * prior[0] + self.sighted_x) / total,
                (prior_weight * prior[1] + self.sighted_y) / total)

    def late_rate(self) -> float | None:
        """The last round's model rate, sum w_i gamma_i, from this round's partials (one
        round late: its gammas needed its D); None if no partial said it."""
        return self.gammas / self.gamma_count if self.gamma_count else None


def partial_message(k: int, site: int, encoding: Encoding, ids: NDArray[np.uint32],
                    sums: SiteSums, rate: tuple[int, float, int]) -> PartialDensity:
    """The PartialDensity of site `site` for round k: its reporters `ids`, `sums`, and the
    last round's (round, gamma sum, count) `rate`."""
    return PartialDensity(k, site, encoding, complex_bytes(sums.rho_sum), sums.weight, ids,
                          sums.sighted, sums.sighted_x, sums.sighted_y,
                          complex_bytes(sums.score_sum), sums.metres_sum, *rate)
