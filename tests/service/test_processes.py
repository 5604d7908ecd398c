"""Real processes: ``actorrl serve`` and ``actorrl agent`` subprocesses on loopback."""

from __future__ import annotations

import os
import signal
import subprocess
import time

import numpy as np
import pytest
from process_support import CLI, SCENARIO, finish, reference, start_agents, start_server, status
from service_support import TOKEN

import actorrl
from actorrl.service.store import StateStore


def test_four_agent_processes_complete_a_run_equal_to_in_process(tmp_path):
    server, port = start_server(tmp_path, 4, 5000)
    agents = start_agents(port, 4)
    results = finish(agents)
    (code, out, err), = finish([server])
    assert code == 0, err
    assert all(rc == 0 for rc, _, _ in results), [e for _, _, e in results]
    ref = reference(4, 5000)
    assert f"finished: {ref.sync_rounds} sync rounds" in out
    assert f"per-agent regret {ref.average_regret[-1]:.1f}" in out
    lines = sorted(o.strip() for _, o, _ in results)
    for i in range(4):
        assert f"agent {i}: 5000 steps, {ref.triggers[i]} sync requests, regret " \
               f"{ref.regret[i, -1]:.1f}" in lines
    assert TOKEN not in out + err  # the token given by the environment is never echoed


def test_a_killed_coordinator_restarts_and_loses_no_acknowledged_sample(tmp_path):
    state = tmp_path / "state.sqlite"
    server, port = start_server(tmp_path, 4, 30000, "--state", str(state))
    agents = start_agents(port, 4, "--retries", "25")  # generous: a loaded CI machine
    deadline = time.time() + 60
    while (s := status(port)) is None or s["rounds"] < 40:
        assert time.time() < deadline, "the run did not start"
        time.sleep(0.05)
    server.send_signal(signal.SIGKILL)
    server.wait()
    store = StateStore(state)
    acknowledged = store.acknowledged_samples()
    store.close()
    assert acknowledged > 0
    server, _ = start_server(tmp_path, 4, 30000, "--state", str(state), port=port)
    results = finish(agents)
    (code, out, err), = finish([server])
    assert code == 0, err
    assert all(rc == 0 for rc, _, _ in results), [e for _, _, e in results]
    store = StateStore(state)
    assert store.get("restarts") == "1"
    # every sample acknowledged before the kill is in the store now, and the run is exact
    assert store.acknowledged_samples() >= acknowledged
    ref = reference(4, 30000)
    snap = store.snapshot(6, 2)
    assert snap["log"]["times"] == list(ref.sync_times)
    assert snap["total"] == ref.sync_samples[-1]
    store.close()
    assert f"finished: {ref.sync_rounds} sync rounds" in out
    assert f"per-agent regret {ref.average_regret[-1]:.1f}" in out


def test_a_vanished_agent_is_timed_out_and_the_fleet_goes_on(tmp_path):
    server, port = start_server(tmp_path, 4, 20000, "--agent-timeout", "3")
    agents = start_agents(port, 4, "--seconds-per-step", "0.0002")
    deadline = time.time() + 60
    while (s := status(port)) is None or s["rounds"] < 30:
        assert time.time() < deadline, (s, server.poll())
        time.sleep(0.05)
    agents[2].send_signal(signal.SIGKILL)
    results = finish([a for i, a in enumerate(agents) if i != 2])
    (code, out, err), = finish([server])
    assert code == 0, err
    assert all(rc == 0 for rc, _, _ in results)
    assert "finished:" in out


def test_an_agent_without_a_coordinator_exits_with_a_clear_message():
    env = {**os.environ, "ACTORRL_TOKEN": TOKEN}
    done = subprocess.run([*CLI, "agent", "--url", "http://127.0.0.1:9", "--retries", "2"],
                          capture_output=True, text=True, env=env, timeout=60)
    assert done.returncode == 1
    assert "error: the coordinator at http://127.0.0.1:9 is gone" in done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize("command", ["serve", "agent"])
def test_help_documents_every_option(command):
    done = subprocess.run([*CLI, command, "--help"], capture_output=True, text=True,
                          env={**os.environ, "COLUMNS": "200"})
    assert done.returncode == 0
    options = {"serve": ["--scenario", "--host", "--port", "--token", "--state",
                         "--algorithm", "--agents", "--seed", "--agent-timeout"],
               "agent": ["--url", "--token", "--agent", "--seconds-per-step", "--retries"]}
    for option in options[command]:
        assert option in done.stdout


def test_http_transport_equals_the_queue_transport():
    mdp = actorrl.envs.riverswim(6)
    for algorithm, agents in [("dist-ucrl", 4), ("mod-ucrl2", 3), ("dist-ucrl", 1)]:
        kwargs = {"algorithm": algorithm, "agents": agents, "horizon": 3000, "seed": 4,
                  "engine": "actors", "speeds": actorrl.durations.exponential([1.0] * agents)}
        queue = actorrl.simulate(mdp, **kwargs)
        http = actorrl.simulate(mdp, transport="http", **kwargs)
        np.testing.assert_array_equal(http.sync_times, queue.sync_times)
        np.testing.assert_array_equal(http.policies, queue.policies)
        np.testing.assert_array_equal(http.triggers, queue.triggers)
        np.testing.assert_allclose(http.regret, queue.regret, rtol=0, atol=1e-9)
        assert http.messages == queue.messages
        # real wire sizes: the agents' POSTs carry an envelope around the message
        for kind in ("counts", "sync_request"):
            if kind in queue.bytes:
                assert http.bytes[kind] > queue.bytes[kind]


def test_gossip_peer_processes_over_http_reach_identical_policies(tmp_path):
    path = tmp_path / "peers.toml"
    path.write_text(SCENARIO.format(agents=4, horizon=2500))
    import socket

    ports = []
    for _ in range(4):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            ports.append(s.getsockname()[1])
    ring = {0: [1, 3], 1: [0, 2], 2: [1, 3], 3: [2, 0]}
    env = {**os.environ, "ACTORRL_TOKEN": TOKEN}
    peers = [
        subprocess.Popen(
            [*CLI, "peer", "-s", str(path), "--id", str(i), "--listen", f"127.0.0.1:{ports[i]}",
             "--peers", ",".join(f"{j}=127.0.0.1:{ports[j]}" for j in ring[i]),
             "--seconds-per-step", "0.0005"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        for i in range(4)
    ]
    results = finish(peers)
    assert all(rc == 0 for rc, _, _ in results), [e for _, _, e in results]
    lines = [out.strip() for _, out, _ in results]
    digests = {line.rsplit("digest ", 1)[1] for line in lines}
    rounds = {line.split(":")[1].split(" sync")[0] for line in lines}
    assert len(digests) == 1 and len(rounds) == 1, lines
    assert all(", 2500 steps," in line for line in lines)
