"""``actorrl serve``, ``actorrl agent`` and ``actorrl peer``: the HTTP coordinator, a
remote agent and a gossip peer (aiohttp and the runtime load inside the commands)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Annotated
from urllib.parse import urlsplit

import typer

from actorrl.cli import app, fail, first_run_notice, need

if TYPE_CHECKING:
    from actorrl.config import RunConfig
    from actorrl.envs import TabularMDP

TOKEN_ENV = "ACTORRL_TOKEN"


@app.command("serve")
def serve(
    scenario: Annotated[Path, typer.Option("--scenario", "-s", metavar="FILE",
                                           help="Scenario file (TOML): the served run is "
                                                "its first algorithm, agent count and seed "
                                                "unless the flags below pick another.")],
    host: Annotated[str, typer.Option(help="Address to listen on.")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="Port to listen on (0: any free port).")] = 8750,
    token: Annotated[str | None, typer.Option(
        help=f"Bearer token agents must send (default: ${TOKEN_ENV}, else a new random "
             "token printed once).")] = None,
    state: Annotated[Path | None, typer.Option(
        help="SQLite file for the coordinator's state; restarting on the same file "
             "resumes the run.")] = None,
    algorithm: Annotated[str | None, typer.Option(
        help="Algorithm (or algorithm entry's label) of the scenario to serve.")
                         ] = None,
    agents: Annotated[int | None, typer.Option(help="Fleet size M (one of the scenario's).")
                      ] = None,
    seed: Annotated[int | None, typer.Option(help="Seed (one of the scenario's).")] = None,
    agent_timeout: Annotated[float, typer.Option(
        help="Seconds an awaited agent may stay silent before it is declared lost.")
    ] = 30.0,
) -> None:
    """Run an HTTP coordinator that remote agents join (see docs/http.md)."""
    need("aiohttp", "http", "actorrl serve")
    import asyncio
    import secrets
    import signal
    import sqlite3

    import msgspec
    from aiohttp import web

    from actorrl.experiments import sweep
    from actorrl.service import live
    from actorrl.service.server import CoordinatorService
    from actorrl.simulate import plan as plan_config

    run = _pick_run(scenario, algorithm, agents, seed)
    if not 0 <= port <= 65535:
        fail(f"--port must be in 0..65535, got {port}")
    if agent_timeout <= 0:
        fail(f"--agent-timeout must be > 0 seconds, got {agent_timeout:g}")
    given = token or os.environ.get(TOKEN_ENV)
    secret = given or secrets.token_urlsafe(24)
    try:
        # a served run is always on the actor runtime, whatever engine the file names
        plan = plan_config(_environment(run),
                           msgspec.structs.replace(run, engine="actors"))
        service = CoordinatorService(plan, secret, state, agent_timeout=agent_timeout)
    except ValueError as exc:
        fail(str(exc))
    except (OSError, sqlite3.Error) as exc:
        fail(f"--state {state}: cannot use it as the state file ({exc}); give the path of "
             "a new or earlier state file in a writable directory")

    first_run_notice()

    async def main() -> None:
        runner = web.AppRunner(service.app(), access_log=None, shutdown_timeout=5.0)
        await runner.setup()
        site = web.TCPSite(runner, host, port)
        try:
            await site.start()
        except OSError as exc:
            await service.close()
            await runner.cleanup()
            fail(f"cannot listen on {host}:{port}: {exc.strerror or exc}")
        bound = runner.addresses[0][1]  # the port bound (the one asked for unless 0)
        typer.echo(f"serving {sweep.describe(run)} for {plan.agents} agents on "
                   f"http://{host}:{bound}", err=True)
        page = f"http://{host}:{bound}{live.PAGE}"
        if given:
            typer.echo(f"live page: {page} (it asks for the token)", err=True)
        else:
            typer.echo(f"token: {secret}")
            typer.echo(f"live page: {page}#token={secret}")
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        done = asyncio.ensure_future(service.done.wait())
        halt = asyncio.ensure_future(stop.wait())
        await asyncio.wait({done, halt}, return_when=asyncio.FIRST_COMPLETED)
        if service.error is not None:
            await service.close()
            await runner.cleanup()
            fail(f"the coordinator stopped: {service.error!r}")
        res = service.result  # set once the run has finished without an error
        if res is not None:
            await asyncio.sleep(0.5)  # let the agents read their last acknowledgements
            typer.echo(f"finished: {res.sync_rounds} sync rounds, per-agent regret "
                       f"{res.average_regret[-1]:.1f} at T = {res.horizon:g}")
        await service.close()
        await runner.cleanup()

    asyncio.run(main())


@app.command("agent")
def agent(
    url: Annotated[str, typer.Option(help="The coordinator's base URL, "
                                          "e.g. http://127.0.0.1:8750.")],
    token: Annotated[str | None, typer.Option(
        help=f"Bearer token (default: ${TOKEN_ENV}).")] = None,
    agent_id: Annotated[int | None, typer.Option(
        "--agent", help="Join as this agent id: a slot nobody holds, or a dead agent's "
                        "(taken over from its last upload). Default: a free slot.")] = None,
    seconds_per_step: Annotated[float, typer.Option(
        help="Wall-clock seconds per unit of simulated time (0: as fast as the coordinator "
             "allows).")] = 0.0,
    retries: Annotated[int, typer.Option(
        help="Retries (exponential backoff) before giving the coordinator up.")] = 8,
) -> None:
    """Run a remote agent process that joins a coordinator and steps its own environment."""
    need("aiohttp", "http", "actorrl agent")
    import asyncio

    from actorrl.runtime.transport.http import ApiError, CoordinatorGone
    from actorrl.service.remote import run_agent

    secret = token or os.environ.get(TOKEN_ENV)
    if not secret:
        fail(f"a bearer token is required: pass --token or set ${TOKEN_ENV}")
    if not seconds_per_step >= 0 or retries < 0:
        fail("--seconds-per-step and --retries must be >= 0")
    base = coordinator_url(url)
    first_run_notice()
    try:
        report = asyncio.run(run_agent(base, secret, agent=agent_id,
                                       seconds_per_unit=seconds_per_step, retries=retries))
    except CoordinatorGone as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    except ApiError as exc:
        typer.echo(f"error: the coordinator refused: {exc}", err=True)
        raise typer.Exit(1) from None
    typer.echo(f"agent {report.agent}: {report.steps} steps, {report.triggers} sync "
               f"requests, regret {report.regret[-1]:.1f}")


def _pick_run(path: Path, algorithm: str | None, agents: int | None,
              seed: int | None) -> RunConfig:
    from actorrl.experiments import scenario as scenarios
    from actorrl.experiments import sweep

    try:
        spec = scenarios.load(path)
    except scenarios.ScenarioError as exc:
        fail(str(exc))
    runs = sweep.expand(spec)
    chosen = [r for r in runs
              if (algorithm is None or algorithm in (r.algorithm, r.name))
              and (agents is None or r.agents == agents)
              and (seed is None or r.seed == seed)]
    if not chosen:
        have = sorted({(r.algorithm, r.agents, r.seed) for r in runs})
        fail(f"no run of {path} has algorithm={algorithm}, agents={agents}, seed={seed}; "
             f"it has (algorithm, agents, seed) in {have[:8]}")
    return chosen[0]


def _environment(run: RunConfig) -> TabularMDP:
    """The MDP of a scenario's run (every run of a sweep names its environment)."""
    if run.environment is None:
        raise ValueError(f"the run {run.name} names no environment")
    return run.environment.build()


@app.command("peer")
def peer(
    scenario: Annotated[Path, typer.Option("--scenario", "-s", metavar="FILE",
                                           help="Scenario file (TOML) of the run (the same "
                                                "for every peer).")],
    peer_id: Annotated[int, typer.Option("--id", help="This peer's index, 0..M-1.")],
    listen: Annotated[str, typer.Option(help="HOST:PORT this peer listens on.")],
    peers: Annotated[str, typer.Option(
        help="This peer's neighbours as ID=HOST:PORT, comma separated "
             "(e.g. 1=127.0.0.1:9001,2=127.0.0.1:9002); the graph must be connected.")],
    token: Annotated[str | None, typer.Option(
        help=f"Bearer token shared by the peers (default: ${TOKEN_ENV}).")] = None,
    seconds_per_step: Annotated[float, typer.Option(
        help="Wall-clock seconds per unit of simulated time.")] = 0.001,
    algorithm: Annotated[str | None, typer.Option(help="Algorithm of the scenario.")] = None,
    agents: Annotated[int | None, typer.Option(help="Fleet size M (one of the scenario's).")
                      ] = None,
    seed: Annotated[int | None, typer.Option(help="Seed (one of the scenario's).")] = None,
    replace: Annotated[bool, typer.Option(
        "--replace", help="Take over peer --id of a running fleet after its process was "
                          "lost: restore it from its neighbours and go on.")] = False,
) -> None:
    """Run a gossip peer process: dist-UCRL with no server, over HTTP between peers."""
    need("aiohttp", "http", "actorrl peer")
    import asyncio

    import msgspec

    from actorrl.service.peer import PeerError, run_peer
    from actorrl.simulate import plan as plan_config

    secret = token or os.environ.get(TOKEN_ENV)
    if not secret:
        fail(f"a bearer token is required: pass --token or set ${TOKEN_ENV}")
    if not seconds_per_step > 0:
        fail(f"--seconds-per-step must be > 0, got {seconds_per_step:g}")
    run = _pick_run(scenario, algorithm, agents, seed)
    host, port = _address("--listen", listen)
    neighbors: dict[int, str] = {}
    for item in filter(None, (p.strip() for p in peers.split(","))):
        ident, _, address = item.partition("=")
        if not ident.isdigit() or not address:
            fail(f"--peers entry {item!r} is not ID=HOST:PORT")
        neighbor_host, neighbor_port = _address("--peers", address)
        neighbors[int(ident)] = f"http://{neighbor_host}:{neighbor_port}"
    central = msgspec.structs.replace(run, engine="actors", mode="central", topology=None,
                                      broadcast="flood", faults=None)
    try:
        plan = plan_config(_environment(run), central)
    except ValueError as exc:
        fail(str(exc))
    if not 0 <= peer_id < plan.agents:
        fail(f"--id must be in 0..{plan.agents - 1}, got {peer_id}")
    if peer_id in neighbors or any(not 0 <= i < plan.agents for i in neighbors):
        fail(f"--peers must name other peers in 0..{plan.agents - 1}")
    if plan.agents > 1 and not neighbors:
        fail(f"--peers names no neighbour: a peer of a fleet of {plan.agents} needs at "
             "least one")
    if plan.algorithm not in ("dist-ucrl", "ucrl2") or plan.speed_aware or plan.latency:
        fail("peers run dist-UCRL with the paper's trigger and no simulated latency")
    first_run_notice()
    try:
        summary = asyncio.run(run_peer(plan, peer_id, (host, port), neighbors, secret,
                                       seconds_per_step, replace=replace))
    except PeerError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    except OSError as exc:
        fail(f"--listen {listen}: cannot listen there ({exc.strerror or exc})")
    typer.echo(f"peer {summary['peer']}: {summary['rounds']} sync rounds, "
               f"{summary['steps']} steps, regret {summary['regret']:.1f}, "
               f"digest {summary['digest'][:16]}")


def _address(flag: str, text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        fail(f"{flag} wants HOST:PORT, got {text!r}")
    return host, int(port)


def coordinator_url(text: str) -> str:
    """``--url`` as a base URL: ``HOST:PORT`` gets ``http://``; other schemes, a missing
    host, a bad port or a query are refused."""
    url = text.strip()
    if "://" not in url:
        url = f"http://{url}"
    parts = urlsplit(url)
    try:
        port = parts.port
    except ValueError:
        port = 0
    if (parts.scheme not in ("http", "https") or not parts.hostname or port == 0
            or parts.query or parts.fragment or parts.netloc.endswith(":")):
        fail(f"--url wants http://HOST:PORT (or HOST:PORT), got {text!r}")
    return url.rstrip("/")
