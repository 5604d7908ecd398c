"""Request and response schemas of the coordinator's HTTP API, their validation, and the
OpenAPI 3 document generated from the same schemas."""

from __future__ import annotations

import math

import msgspec

from actorrl.runtime import messages as msg
from actorrl.runtime.plan import RunPlan

VERSION = "v1"


class JoinRequest(msgspec.Struct, forbid_unknown_fields=True):
    """``agent``: take this slot (a reconnection sends its ``X-Agent-Key``; a new process
    takes a silent agent's slot over); null: the first slot nobody has held."""

    agent: int | None = None


class JoinResponse(msgspec.Struct):
    """``key``: send it as ``X-Agent-Key`` with every later request. ``resume``: a
    replacement's position (the agent's after its last acknowledged upload), else null."""

    agent: int
    plan: RunPlan
    key: str
    resume: msg.AgentState | None = None


class Ack(msgspec.Struct):
    ok: bool
    duplicate: bool = False


class EventList(msgspec.Struct):
    events: list[dict]


class PolicyView(msgspec.Struct):
    epoch: int
    time: float
    policy: list[int]
    visits: list[list[int]]


class AgentStatus(msgspec.Struct):
    agent: int
    joined: bool
    connected: bool
    last_seen: float | None
    lost: bool
    replacements: int = 0


class Status(msgspec.Struct):
    state: str
    algorithm: str
    agents: int
    joined: int
    epoch: int
    rounds: int
    horizon: float
    restarts: int


class Metrics(msgspec.Struct):
    rounds: int
    messages: dict[str, int]
    bytes: dict[str, int]
    control_messages: dict[str, int]
    agents: list[AgentStatus]


class Error(msgspec.Struct):
    error: str
    status: int


class Invalid(ValueError):
    """A request that is well-formed JSON but not acceptable: (status, message)."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


def check_message(message: msg.Message, plan: RunPlan, epoch: int) -> None:
    """Semantic checks of an agent's message against the run (raise :class:`Invalid`)."""
    if hasattr(message, "epoch") and message.epoch > epoch:  # a past epoch: a late retry
        raise Invalid(409, f"message is for epoch {message.epoch}, the current epoch is "
                           f"{epoch}: fetch the events and answer the latest")
    if isinstance(message, msg.Counts):
        check_counts(message, plan.n_states, plan.n_actions)
    elif isinstance(message, msg.SyncRequest | msg.Progress):
        trigger = message.trigger if isinstance(message, msg.Progress) else None
        for value in (message.time, trigger):
            check_time(value, plan.horizon)
    elif isinstance(message, msg.Report) and (
            len(message.regret) != len(plan.checkpoints)
            or len(message.pseudo_regret) != len(plan.checkpoints)):
        raise Invalid(422, f"a report needs {len(plan.checkpoints)} regret values, one "
                           "per checkpoint")


def check_time(value: float | None, horizon: float) -> None:
    """A simulated time of a message must lie in ``[0, horizon]`` (raise :class:`Invalid`)."""
    if value is not None and not (math.isfinite(value) and 0 <= value <= horizon):
        raise Invalid(422, f"time {value} is outside [0, horizon = {horizon}]")


def check_counts(message: msg.Counts, n_states: int, n_actions: int) -> None:
    """An upload's samples must be consistent and inside the MDP (raise :class:`Invalid`)."""
    if message.steps < 0:
        raise Invalid(422, f"steps must be >= 0, got {message.steps}")
    total = 0
    for k, (s, a, s2, count) in enumerate(message.transitions):
        if not (0 <= s < n_states and 0 <= a < n_actions and 0 <= s2 < n_states):
            raise Invalid(422, f"transitions[{k}] = {[s, a, s2, count]} is outside "
                               f"S = {n_states}, A = {n_actions}")
        if count < 1:
            raise Invalid(422, f"transitions[{k}] has count {count}: counts are >= 1")
        total += count
    if total != message.steps:
        raise Invalid(422, f"steps = {message.steps} but the transitions count {total}")
    if len(message.pairs) != len(message.reward_sums):
        raise Invalid(422, f"{len(message.pairs)} pairs but {len(message.reward_sums)} "
                           "reward sums: give one sum per pair")
    visits: dict[tuple[int, int], int] = {}
    for s, a, _, count in message.transitions:
        visits[(s, a)] = visits.get((s, a), 0) + count
    for k, ((s, a), r) in enumerate(zip(message.pairs, message.reward_sums, strict=True)):
        if (s, a) not in visits:
            raise Invalid(422, f"pairs[{k}] = {[s, a]} has no transition in this upload")
        if not (math.isfinite(r) and 0.0 <= r <= visits[(s, a)]):
            raise Invalid(422, f"reward_sums[{k}] = {r} is not in [0, {visits[(s, a)]}] "
                               "(rewards lie in [0, 1])")


def openapi() -> dict:
    """The OpenAPI 3 document of the API (schemas generated from the code's types)."""
    from actorrl.runtime.transport.http import Envelope, Event

    types = [JoinRequest, JoinResponse, Ack, EventList, PolicyView, Status, Metrics, Error,
             Envelope, Event]
    refs, components = msgspec.json.schema_components(
        types, ref_template="#/components/schemas/{name}")
    ref = dict(zip([t.__name__ for t in types], refs, strict=True))

    def body(name: str) -> dict:
        return {"required": True, "content": {"application/json": {"schema": ref[name]}}}

    def reply(name: str, description: str) -> dict:
        return {"description": description,
                "content": {"application/json": {"schema": ref[name]}}}

    errors = {str(code): reply("Error", text) for code, text in [
        (400, "malformed JSON"), (401, "no bearer token"), (403, "wrong bearer token"),
        (409, "conflict with the run's state (future epoch, fleet full, not joined, lost)"),
        (413, "body too large"), (422, "invalid content")]}
    agent_param = {"name": "agent", "in": "query", "required": True,
                   "schema": {"type": "integer", "minimum": 0}}
    after_param = {"name": "after", "in": "query", "required": False,
                   "schema": {"type": "integer", "minimum": 0}}
    paths = {
        "/v1/join": {"post": {"summary": "Join the fleet (or rejoin with an agent id)",
                              "requestBody": body("JoinRequest"),
                              "responses": {"200": reply("JoinResponse", "agent id and plan"),
                                            **errors}}},
        "/v1/events": {"get": {"summary": "Long-poll the agent's events after a number",
                               "parameters": [agent_param, after_param,
                                              {"name": "timeout", "in": "query",
                                               "schema": {"type": "number", "minimum": 0}}],
                               "responses": {"200": reply("EventList", "events"), **errors}}},
        "/v1/ws": {"get": {"summary": "WebSocket pushing the agent's events (Event frames)",
                           "parameters": [agent_param, after_param],
                           "responses": {"101": {"description": "switching protocols"},
                                         **errors}}},
        "/v1/policy": {"get": {"summary": "The current epoch's policy and N",
                               "responses": {"200": reply("PolicyView", "policy"), **errors}}},
        "/v1/status": {"get": {"summary": "The run's state",
                               "responses": {"200": reply("Status", "status"), **errors}}},
        "/v1/metrics": {"get": {"summary": "Rounds, messages, bytes and per-agent last seen",
                                "responses": {"200": reply("Metrics", "metrics"), **errors}}},
        "/v1/openapi.json": {"get": {"summary": "This document", "security": [],
                                     "responses": {"200": {"description": "OpenAPI 3"}}}},
    }
    for path, kind in [("progress", "Progress"), ("sync", "SyncRequest"),
                       ("counts", "Counts"), ("report", "Report")]:
        paths[f"/v1/{path}"] = {"post": {
            "summary": f"Send a {kind} message (an Envelope naming the event it answers)",
            "requestBody": body("Envelope"),
            "responses": {"200": reply("Ack", "accepted (or a duplicate, ignored)"), **errors}}}
    return {
        "openapi": "3.1.0",
        "info": {"title": "actorrl coordinator", "version": VERSION},
        "components": {"schemas": components,
                       "securitySchemes": {"bearer": {"type": "http", "scheme": "bearer"}}},
        "security": [{"bearer": []}],
        "paths": paths,
    }
