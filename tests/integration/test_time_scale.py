"""A time scale only speeds a run up: the same seeded mission models the same channel at
time scales 1, 5 and 20 in one process (the model clock), and over processes (the channel
service's lockstep clock) as in one process at every time scale, with no frame late.
Medium statistics are compared as a held-out check would: two-proportion z-tests on the
share of frames lost to the medium, Poisson z on the frames decided and the collisions,
binomial z on the reports."""

from __future__ import annotations

import json
import math

import pytest

from qswarm_net.swarm import Mission, run_swarm
from qswarm_net.testing import free_endpoint
from qswarm_net.transport import SessionConfig, run_modelled

from testkit import free_port, run_qswarm

ROBOTS, ROUNDS, SEED = 16, 4, 4
MEDIUM_CAUSES = ("channel_busy", "collision")
TX_CAUSES = (*MEDIUM_CAUSES, "duty_cycle", "queue_full")
Z_LIMIT = 5.0


def _medium(data: dict) -> dict[str, float]:
    """Frames decided, lost to the medium, and reports, of a result's JSON form."""
    link = data["link_stats"]
    drops = link["drops"]
    decided = link["frames_sent"] + sum(drops.get(c, 0) for c in TX_CAUSES)
    rounds = data["rounds"]
    return {"decided": decided, "lost": sum(drops.get(c, 0) for c in MEDIUM_CAUSES),
            "rounds": len(rounds), "reports": sum(r["reports"] for r in rounds[1:]),
            "asked": ROBOTS * (len(rounds) - 1)}


def _z_share(a: float, n: float, b: float, m: float) -> float:
    """Two-proportion z of a/n against b/m."""
    pooled = (a + b) / (n + m)
    se = math.sqrt(pooled * (1 - pooled) * (1 / n + 1 / m)) or 1.0
    return abs(a / n - b / m) / se


def _agree(one: dict[str, float], other: dict[str, float]) -> dict[str, float]:
    """The z of each statistic between two runs."""
    per_round = (one["decided"] / one["rounds"], other["decided"] / other["rounds"])
    rate_se = math.sqrt(per_round[0] / one["rounds"] + per_round[1] / other["rounds"])
    return {
        "loss": _z_share(one["lost"], one["decided"], other["lost"], other["decided"]),
        "frames_per_round": abs(per_round[0] - per_round[1]) / rate_se,
        "reports": _z_share(one["reports"], one["asked"], other["reports"], other["asked"]),
    }


def _run(time_scale: float, *, link: str = "zigbee") -> dict:
    swarm = f"scale{free_port()}"
    mission = Mission.checked(robots=ROBOTS, link=link, strategy="cptp", seed=SEED,
                              iterations=ROUNDS, tolerance=0.0, time_scale=time_scale,
                              swarm=swarm)
    session = SessionConfig(swarm=swarm, listen=(f"tcp/127.0.0.1:{free_port()}",))
    return run_modelled(run_swarm(mission, session=session)).as_dict()


def test_run_models_the_same_channel_at_time_scales_1_5_and_20():
    runs = {scale: _run(scale) for scale in (1.0, 5.0, 20.0)}
    base = _medium(runs[1.0])
    assert base["decided"] > 100 and base["lost"] > 0  # a contended channel, measured
    for scale in (5.0, 20.0):
        z = _agree(base, _medium(runs[scale]))
        assert max(z.values()) < Z_LIMIT, (scale, z, base, _medium(runs[scale]))
    for data in runs.values():
        host = data["host"]
        assert host["wait_modelled_s"] == 0.0  # the model clock: no host wait is modelled
        assert set(host) == {"kept_up", "late_frames", "behind_s", "wait_modelled_s"}


def _collisions_z(one: dict, other: dict) -> float:
    """Poisson z of two runs' collision counts."""
    a, b = one["link_stats"]["collisions"], other["link_stats"]["collisions"]
    return abs(a - b) / math.sqrt(max(a + b, 1))


@pytest.mark.parametrize(("link", "scales"), [("zigbee", ("1", "5", "20")),
                                              ("wifi", ("5", "20"))])
def test_launch_models_the_channel_of_one_process_at_every_time_scale(tmp_path, link, scales):
    """Over processes every clock is the channel service's lockstep clock: no frame is
    late, whatever the time scale asks of the host, and the medium is one process's."""
    one_data = _run(1.0, link=link)
    one = _medium(one_data)
    for scale in scales:
        out = tmp_path / f"launch{scale}.json"
        proc = run_qswarm("launch", "--robots", str(ROBOTS), "--processes", "2",
                          "--link", link, "--strategy", "cptp", "--seed", str(SEED),
                          "--iterations", str(ROUNDS), "--tolerance", "0",
                          "--time-scale", scale, "--quiet", "--json", str(out),
                          "--logs", str(tmp_path / f"logs{scale}"), "-l", free_endpoint())
        assert proc.returncode == 0, proc.stderr
        data = json.loads(out.read_text())
        host, channel = data["host"], data["channel"]
        assert channel["ticks"] > 0 and channel["clock_stalls"] == 0, channel
        assert host["late_frames"] == 0 and host["kept_up"], (scale, host)
        assert host["wait_modelled_s"] == 0.0  # hops take no modelled time
        launched = _medium(data)
        z = _agree(one, launched) | {"collisions": _collisions_z(one_data, data)}
        assert max(z.values()) < Z_LIMIT, (scale, z, one, launched)
