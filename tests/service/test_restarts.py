"""``actorrl serve`` killed (SIGKILL) with 8 agent processes at three moments — before the
first sync, mid-epoch, between a cut and its broadcast — and an agent process killed and
replaced: every run ends equal to ``simulate``."""

from __future__ import annotations

import os
import signal
import subprocess
import time

from process_support import CLI, finish, reference, start_agents, start_server, status
from service_support import TOKEN

AGENTS = 8
PATIENT = ("--agent-timeout", "600")  # agents compiling kernels on a loaded machine are slow


def wait_for(port, condition, what, timeout=600):
    deadline = time.time() + timeout
    while not condition(s := status(port)):
        assert time.time() < deadline, f"{what}: {s}"
        time.sleep(0.05)


def assert_equal_to_simulate(out, results, horizon):
    ref = reference(AGENTS, horizon)
    assert f"finished: {ref.sync_rounds} sync rounds" in out, out
    assert f"per-agent regret {ref.average_regret[-1]:.1f}" in out, out
    lines = {o.strip() for _, o, _ in results}
    for i in range(AGENTS):
        assert f"agent {i}: {ref.steps[i]} steps, {ref.triggers[i]} sync requests, regret " \
               f"{ref.regret[i, -1]:.1f}" in lines, (i, lines)


def run_with_a_kill(tmp_path, horizon, kill, env=None):
    """Serve with a state file, kill the server when ``kill(port, agents)`` returns, start it
    again on the same file and port; returns the final outputs."""
    state = tmp_path / "state.sqlite"
    server, port = start_server(tmp_path, AGENTS, horizon, "--state", str(state), *PATIENT,
                                env=env)
    agents = kill(server, port)
    server.wait(timeout=120)
    assert server.returncode == -signal.SIGKILL
    server, _ = start_server(tmp_path, AGENTS, horizon, "--state", str(state), *PATIENT,
                             port=port)
    if len(agents) < AGENTS:
        agents += start_agents(port, AGENTS - len(agents), "--retries", "25")
    results = finish(agents, timeout=240)
    (code, out, err), = finish([server], timeout=240)
    assert code == 0, (err, [e[-800:] for _, _, e in results])
    assert all(rc == 0 for rc, _, _ in results), [e for _, _, e in results]
    return out, results


def test_serve_killed_before_the_first_sync(tmp_path):
    def kill(server, port):
        agents = start_agents(port, AGENTS // 2, "--retries", "25")
        wait_for(port, lambda s: s and s["joined"] == AGENTS // 2, "half the fleet joins")
        server.send_signal(signal.SIGKILL)
        return agents

    out, results = run_with_a_kill(tmp_path, 3000, kill)
    assert_equal_to_simulate(out, results, 3000)


def test_serve_killed_mid_epoch(tmp_path):
    def kill(server, port):
        agents = start_agents(port, AGENTS, "--retries", "25")
        wait_for(port, lambda s: s and s["rounds"] >= 20, "the run reaches round 20")
        server.send_signal(signal.SIGKILL)
        return agents

    out, results = run_with_a_kill(tmp_path, 6000, kill)
    assert_equal_to_simulate(out, results, 6000)


def test_serve_killed_between_a_cut_and_its_broadcast(tmp_path):
    def kill(server, port):
        return start_agents(port, AGENTS, "--retries", "25")

    env = {**os.environ, "ACTORRL_FAULT_KILL_AFTER_CUT": "12"}
    out, results = run_with_a_kill(tmp_path, 3000, kill, env=env)
    assert_equal_to_simulate(out, results, 3000)


def test_a_killed_agent_process_is_replaced_and_the_run_is_exact(tmp_path):
    horizon = 6000
    server, port = start_server(tmp_path, AGENTS, horizon, *PATIENT)
    agents = [start_agents(port, 1, "--agent", str(i), "--seconds-per-step", "0.0005")[0]
              for i in range(AGENTS)]
    wait_for(port, lambda s: s and s["rounds"] >= 20, "the run reaches round 20")
    agents[3].send_signal(signal.SIGKILL)
    agents[3].wait()
    time.sleep(2.5)  # silent for longer than the hold: its slot can be taken over
    replacement = start_agents(port, 1, "--agent", "3", "--seconds-per-step", "0.0005")
    results = finish([a for i, a in enumerate(agents) if i != 3] + replacement, timeout=240)
    (code, out, err), = finish([server], timeout=240)
    assert code == 0, err
    assert all(rc == 0 for rc, _, _ in results), [e for _, _, e in results]
    assert_equal_to_simulate(out, results, horizon)


def test_a_second_process_for_a_live_agent_is_refused(tmp_path):
    server, port = start_server(tmp_path, 2, 200000)
    first = start_agents(port, 1, "--agent", "1", "--seconds-per-step", "0.01")
    wait_for(port, lambda s: s and s["joined"] == 1, "agent 1 joins")
    second = subprocess.run([*CLI, "agent", "--url", f"http://127.0.0.1:{port}", "--agent", "1"],
                            capture_output=True, text=True,
                            env={**os.environ, "ACTORRL_TOKEN": TOKEN}, timeout=60)
    assert second.returncode == 1
    assert "held by a live process" in second.stderr and "Traceback" not in second.stderr
    for process in (*first, server):
        process.kill()
        process.wait()
