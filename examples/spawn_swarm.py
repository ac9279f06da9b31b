"""Spawn a swarm from Python and print how it converges.

    python examples/spawn_swarm.py --robots 10 --link zigbee --iterations 30

A coordinator and N robot agents start in this process on a private loopback endpoint;
each round prints the trace distance D_k between the swarm's density matrix and the
target state (docs/experiments.md, docs/cli.md).
"""

from __future__ import annotations

import argparse

from qswarm_net.swarm import Mission, run_swarm
from qswarm_net.transport import SessionConfig, free_port
from qswarm_net.transport import run as run_precise  # asyncio.run with microsecond timers

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--robots", type=int, default=10)
parser.add_argument("--link", default="zigbee", help="a profile name or a TOML file")
parser.add_argument("--strategy", default="cptp", help="hybrid, cptp or pure-cptp")
parser.add_argument("--iterations", type=int, default=30)
parser.add_argument("--time-scale", type=float, default=10.0, help="run the link this much faster")
args = parser.parse_args()

# One Mission describes the run (as `qswarm run --file` reads it); the session listens on a
# free loopback port.
endpoint = f"tcp/127.0.0.1:{free_port(7447)}"
mission = Mission.checked(
    robots=args.robots, link=args.link, strategy=args.strategy, iterations=args.iterations,
    tolerance=1e-3, seed=1, time_scale=args.time_scale, swarm="example",
)
session = SessionConfig(swarm="example", listen=(endpoint,))


def on_round(record: dict) -> None:
    # Called by the coordinator after every round.
    print(f"round {record['round']:3d}  D = {record['trace_distance']:.4f}  "
          f"reports {record['reports']}  missing {record['missing']}")


result = run_precise(run_swarm(mission, session=session, on_round=on_round))
data = result.as_dict()  # the documented JSON schema of `qswarm run --json`
print(f"{data['robots']} robots on {data['link']}: D {data['initial']['trace_distance']:.4f} -> "
      f"{data['final']['trace_distance']:.4f} in {len(data['rounds'])} rounds, "
      f"converged: {data['converged']}")
print(f"messages sent {data['messages']['sent']}, delivered {data['messages']['delivered']}, "
      f"dropped {data['messages']['dropped']}")
