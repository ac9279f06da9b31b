"""One radio channel across processes against one process, on the same load.

Run by hand: `python bench/bench_channel.py [--links lora-sf7,zigbee] [--processes 3]
[--scale 1.0]`.

For each link, four runs of the same seeded Poisson load of PositionUpdates
(tests/channel_load.py, the load of tests/integration/test_channel_processes.py,
times `--scale` in nodes): all nodes in one process on a virtual clock (the model's exact
answer: the reference), all nodes in one process in real time (what `qswarm run` does; its
CPU is the baseline of the cost column), the nodes over K processes through a `qswarm
channel` service (shared), and over K processes each modelling its own channel (separate,
what a swarm over processes had before). It prints per run the delivery ratio, the
modelled transmit delay p50/p90, the comparison with the reference (|z| of the delivery
ratios and the KS distance of the delays, with their alpha = 1e-5 bounds), the service's
late frames, wall time, and CPU per frame of every process of the run together, with its
ratio to the one real-time process's.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # channel_load

# (link, time scale, nodes, frames per node per modelled s, modelled s)
LOADS = {
    "lora-sf7": ("lora-sf7", 50.0, 300, 0.05, 200.0),
    "zigbee": ("zigbee", 4.0, 50, 3.0, 15.0),
}


def main() -> None:
    from qswarm_net.swarm import format_ids, split_ids

    from channel_load import compare, run_split

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--links", default="lora-sf7,zigbee")
    parser.add_argument("--processes", type=int, default=3)
    parser.add_argument("--scale", type=float, default=1.0, help="multiply the nodes")
    args = parser.parse_args()
    print(f"{'link':9} {'run':9} {'K':>2} {'offered':>7} {'ratio':>7} {'p50 ms':>9} "
          f"{'p90 ms':>9} {'|z|':>6} {'KS':>6} {'KS max':>6} {'late':>5} {'wall s':>6} "
          f"{'cpu/frame':>10} {'x base':>6} {'service':>8}")
    for name in args.links.split(","):
        link, scale, nodes, rate, duration = LOADS[name]
        nodes = max(int(nodes * args.scale), args.processes)
        common = dict(link=link, rate=rate, duration=duration, time_scale=scale, seed=1)
        with tempfile.TemporaryDirectory() as tmp:
            runs = {
                "virtual": run_split(Path(tmp) / "virtual", channel="local", virtual=True,
                                     splits=[format_ids(range(1, nodes + 1))], **common),
                "one": run_split(Path(tmp) / "one", channel="local",
                                 splits=[format_ids(range(1, nodes + 1))], **common),
                "shared": run_split(Path(tmp) / "shared", channel="shared",
                                    splits=[format_ids(i) for i in
                                            split_ids(nodes, args.processes)], **common),
                "separate": run_split(Path(tmp) / "separate", channel="local",
                                      splits=[format_ids(i) for i in
                                              split_ids(nodes, args.processes)], **common),
            }
        base_cpu = runs["one"]["cpu_s"] / runs["one"]["offered"]
        for label, r in runs.items():
            d = np.asarray(r["delays_s"]) * 1e3
            c = compare(runs["virtual"], r)
            cpu = r["cpu_s"] / r["offered"]
            late = r.get("service", {}).get("late", "-")
            service = r.get("service", {}).get("cpu_s")
            service = "-" if service is None else f"{service / r['offered'] * 1e6:.0f}us"
            print(f"{link:9} {label:9} {r['processes']:>2} {r['offered']:>7} "
                  f"{r['sent'] / r['offered']:>7.4f} {np.median(d):>9.2f} "
                  f"{np.quantile(d, 0.9):>9.2f} {c['z']:>6.2f} {c['ks']:>6.3f} "
                  f"{c['ks_bound']:>6.3f} {late!s:>5} {r['wall_s']:>6.1f} "
                  f"{cpu * 1e6:>8.0f}us {cpu / base_cpu:>6.2f} {service:>8}")


if __name__ == "__main__":
    main()
