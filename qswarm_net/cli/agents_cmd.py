"""`qswarm agents --ids 1-250`: many robot agents in one process, on one Zenoh session.

The robots wait for the coordinator's mission, refuse it when this process's flags differ
(exit code 2), run it, and the process exits 0 at MissionComplete, printing its robots'
counters.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from qswarm_net.cli._flags import add_json_flag, add_mission_flags
    from qswarm_net.cli._secure import add_secure_flags
    from qswarm_net.transport import add_zenoh_arguments

    parser.add_argument("--ids", required=True, metavar="IDS",
                        help="the robot ids this process hosts: ids and ranges, "
                             "e.g. 1-10,15,20-30")
    # the robots are built from the mission the coordinator announces; these settings
    # must agree with it (link, time scale, strategy, encoding, seed)
    add_mission_flags(parser, robot_side_only=True,
                      only=("link", "strategy", "seed", "encoding", "time_scale", "swarm",
                            "join_timeout", "robot"))
    add_json_flag(parser, "this process's counters")
    add_zenoh_arguments(parser, swarm=False)
    add_secure_flags(parser, node=None)


def run(args: argparse.Namespace) -> int:
    import dataclasses

    from protocol import keys
    from qswarm_net.cli._flags import mission_from_args, run_swarm_process
    from qswarm_net.cli._secure import check_secure_link, secure_folder, session_from_args
    from qswarm_net.errors import ConfigError
    from qswarm_net.quantum import limit_blas_threads
    from qswarm_net.swarm import AgentsConfig, absolute_robot_entries, mission_link, parse_ids

    limit_blas_threads(1)  # a swarm's math is small: a second BLAS thread only spins

    ids = parse_ids(args.ids)
    mission = mission_from_args(args)
    args.swarm = mission.swarm
    robot_session = None
    name = None
    folder = secure_folder(args)
    host = None if folder is None else (getattr(args, "as_node", None) or folder.host_for(ids))
    if host is not None:  # one identity and session for the robots of this host
        assert folder is not None
        folder.node(host)
        session = dataclasses.replace(
            folder.session_config(host, swarm=mission.swarm, robots=ids),
            connect=tuple(getattr(args, "connect", ()) or ()))
        name = host
    elif folder is not None:  # one session and identity a robot
        def robot_session(robot_id: int):
            return session_from_args(args, embedded=False, node=keys.robot_name(robot_id))

        session = robot_session(ids[0])
        for robot_id in ids[1:]:  # every robot has an identity, before any session opens
            try:
                robot_session(robot_id)
            except ConfigError as err:
                raise ConfigError("ids", err.reason) from None
    else:
        session = session_from_args(args, embedded=True)
    config = AgentsConfig(ids=ids, session=session, mission=mission, name=name,
                          robot_session=robot_session)
    # a bad --link fails here, before any session opens (with --secure, one without room
    # for an auth block)
    check_secure_link(args, mission_link(mission))
    absolute_robot_entries(mission.robot)  # and a robot class that does not load
    return run_swarm_process(_main(config, args), mission)


async def _main(config, args: argparse.Namespace) -> int:
    import asyncio

    from qswarm_net.cli._flags import until_signal, write_json
    from qswarm_net.errors import ExitCode
    from qswarm_net.swarm import JoinError, format_ids, run_agents

    ready = asyncio.Event()
    hosts: list = []

    async def work(stop) -> int:
        task = asyncio.ensure_future(run_agents(config, ready=ready, host_out=hosts))
        ready_wait = asyncio.ensure_future(ready.wait())
        stopper = asyncio.ensure_future(stop.wait())
        try:
            await asyncio.wait([task, ready_wait], return_when=asyncio.FIRST_COMPLETED)
            if ready.is_set():
                print(f"robots {format_ids(config.ids)} joined swarm {config.session.swarm}",
                      flush=True)
            await asyncio.wait([task, stopper], return_when=asyncio.FIRST_COMPLETED)
        finally:
            ready_wait.cancel()
            stopper.cancel()
        interrupted = not task.done()
        failure: JoinError | None = None
        if interrupted:
            report = hosts[0].report() if hosts and hosts[0].agents else None
            task.cancel()
            await asyncio.gather(task, return_exceptions=True)
        else:
            try:
                report = task.result()  # raises the process's error, if any
            except JoinError as err:  # the robots ran, then the coordinator did not come back
                if not (hosts and hosts[0].agents):
                    raise
                report, failure = hosts[0].report(), err
        if report is not None:
            counters = ", ".join(f"{k} {v}" for k, v in sorted(report.counters.items()))
            print(f"{len(report.ids)} robots, {report.completed} completed; {counters}",
                  flush=True)
            if args.json:
                write_json(args.json, report.as_dict())
        if failure is not None:
            raise failure
        return ExitCode.INTERRUPTED if interrupted else ExitCode.OK

    return await until_signal(work)


__all__ = ["add_arguments", "run"]
