"""Request and response schemas of the coordinator's HTTP API, their validation, and the
OpenAPI 3 document generated from the same schemas."""

from __future__ import annotations

import math
from dataclasses import dataclass

import msgspec
import numpy as np

from actorrl.runtime import messages as msg
from actorrl.runtime.coordinator import SyncLog
from actorrl.runtime.plan import RunPlan
from actorrl.service.bounds import StepBound
from actorrl.service.grants import Grants

VERSION = "v1"
MAX_LINE = 8190
"""The longest request line and header the server reads (aiohttp's parser refuses longer,
in plain text)."""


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


class RoundSeconds(msgspec.Struct):
    """Wall-clock seconds from each cut to the next policy: every round, p50 and p95."""

    rounds: list[float]
    p50: float | None
    p95: float | None

    @classmethod
    def of(cls, seconds: list[float]) -> RoundSeconds:
        if not seconds:
            return cls([], None, None)
        p50, p95 = (float(q) for q in np.quantile(seconds, [0.5, 0.95]))
        return cls(list(seconds), p50, p95)


class Metrics(msgspec.Struct):
    rounds: int
    messages: dict[str, int]
    bytes: dict[str, int]
    control_messages: dict[str, int]
    agents: list[AgentStatus]
    round_seconds: RoundSeconds


class Error(msgspec.Struct):
    error: str
    status: int


class Invalid(ValueError):
    """A request that is well-formed JSON but not acceptable: (status, message)."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass(frozen=True)
class Context:
    """What a message is checked against besides the plan: the event it answers (its
    number ``reply_to``), the events sent and cuts made (``grants``), the agents' step
    bounds and the coordinator's log (sync times and policies)."""

    reply_to: int
    grants: Grants
    steps: list[StepBound]
    log: SyncLog


def check_message(message: msg.AgentMessage, plan: RunPlan, epoch: int,
                  context: Context | None = None) -> None:
    """Semantic checks of an agent's message against the run (raise :class:`Invalid`):
    422 for what the served OpenAPI document excludes (indices, times beyond the plan),
    409 for what conflicts with the run (epochs, the event answered, step bounds)."""
    if hasattr(message, "epoch") and message.epoch > epoch:
        raise Invalid(409, f"message is for epoch {message.epoch}, the current epoch is "
                           f"{epoch}: fetch the events and answer the latest")
    if hasattr(message, "agent") and message.agent >= plan.agents:
        raise Invalid(422, f"agent must be in 0..{plan.agents - 1}, got {message.agent}")
    if isinstance(message, msg.Counts):
        check_counts(message, plan.n_states, plan.n_actions)
    elif isinstance(message, msg.SyncRequest | msg.Progress):
        trigger = message.trigger if isinstance(message, msg.Progress) else None
        for value in (message.time, trigger, *(getattr(message, "times", None) or ())):
            check_time(value, plan.horizon)
        if isinstance(message, msg.Progress):
            check_steps_reported(message, plan)
    elif isinstance(message, msg.Report) and (
            len(message.regret) != len(plan.checkpoints)
            or len(message.pseudo_regret) != len(plan.checkpoints)):
        raise Invalid(422, f"a report needs {len(plan.checkpoints)} regret values, one "
                           "per checkpoint")
    if context is not None:
        check_against_run(message, plan, context)


def check_time(value: float | None, horizon: float) -> None:
    """A simulated time of a message must lie in ``[0, horizon]`` (raise :class:`Invalid`)."""
    if value is not None and not (math.isfinite(value) and 0 <= value <= horizon):
        raise Invalid(422, f"time {value} is outside [0, horizon = {horizon}]")


def check_steps_reported(message: msg.Progress, plan: RunPlan) -> None:
    """mod-UCRL2's progress lists its steps (as many times as pairs, inside the MDP);
    the other algorithms' do not."""
    if not plan.interleaved:
        if message.times is not None or message.pairs is not None:
            raise Invalid(409, f"a {plan.algorithm} progress carries no times or pairs")
        return
    if message.times is None or message.pairs is None or message.trigger is not None:
        raise Invalid(409, "a mod-ucrl2 progress carries times and pairs and no trigger")
    if len(message.times) != len(message.pairs):
        raise Invalid(409, f"{len(message.times)} times but {len(message.pairs)} pairs: "
                           "give one pair per step")
    for k, (s, a) in enumerate(message.pairs):
        if not (s < plan.n_states and a < plan.n_actions):
            raise Invalid(422, f"pairs[{k}] = {[s, a]} is outside S = {plan.n_states}, "
                               f"A = {plan.n_actions}")


def check_counts(message: msg.Counts, n_states: int, n_actions: int, *,
                 max_steps: int | None = None, exact_steps: int | None = None) -> None:
    """An upload's samples must be consistent and inside the MDP (raise :class:`Invalid`):
    indices in range (422), counts >= 1, each row and pair once, steps equal to the
    counts' sum and within ``max_steps`` (or equal to ``exact_steps``), one reward sum in
    ``[0, visits]`` per visited pair (409)."""
    if message.steps < 0:
        raise Invalid(422, f"steps must be >= 0, got {message.steps}")
    total = 0
    visits: dict[tuple[int, int], int] = {}
    rows: set[tuple[int, int, int]] = set()
    for k, (s, a, s2, count) in enumerate(message.transitions):
        if not (0 <= s < n_states and 0 <= a < n_actions and 0 <= s2 < n_states):
            raise Invalid(422, f"transitions[{k}] = {[s, a, s2, count]} is outside "
                               f"S = {n_states}, A = {n_actions}")
        if count < 1:
            raise Invalid(422, f"transitions[{k}] has count {count}: counts are >= 1")
        if (s, a, s2) in rows:
            raise Invalid(409, f"transitions[{k}] repeats {[s, a, s2]}: list each (s, a, "
                               "s') once")
        rows.add((s, a, s2))
        total += count
        visits[(s, a)] = visits.get((s, a), 0) + count
    if total != message.steps:
        raise Invalid(409, f"steps = {message.steps} but the transitions count {total}")
    if exact_steps is not None and message.steps != exact_steps:
        raise Invalid(409, f"agent {message.agent} completed {exact_steps} steps in epoch "
                           f"{message.epoch}, not {message.steps}")
    if max_steps is not None and message.steps > max_steps:
        raise Invalid(409, f"agent {message.agent} can have completed at most {max_steps} "
                           f"steps in epoch {message.epoch}, not {message.steps}")
    if len(message.pairs) != len(message.reward_sums):
        raise Invalid(409, f"{len(message.pairs)} pairs but {len(message.reward_sums)} "
                           "reward sums: give one sum per pair")
    if len(message.pairs) != len(visits):
        raise Invalid(409, f"{len(visits)} pairs have transitions but {len(message.pairs)} "
                           "are listed: list each visited pair once")
    seen: set[tuple[int, int]] = set()
    for k, ((s, a), r) in enumerate(zip(message.pairs, message.reward_sums, strict=True)):
        if (s, a) not in visits or (s, a) in seen:
            raise Invalid(409, f"pairs[{k}] = {[s, a]} has no transition in this upload "
                               "or is listed twice")
        seen.add((s, a))
        if not (math.isfinite(r) and 0.0 <= r <= visits[(s, a)]):
            raise Invalid(409, f"reward_sums[{k}] = {r} is not in [0, {visits[(s, a)]}] "
                               "(rewards lie in [0, 1])")


def check_against_run(message: msg.AgentMessage, plan: RunPlan, context: Context) -> None:
    """The message against the event it answers and the steps its agent can have made
    (raise :class:`Invalid` 409). Durations are a pure function of the step, so counts,
    times and step totals are exact where the event is known."""
    agent = message.agent
    steps = context.steps[agent]
    grant = context.grants.event(agent, context.reply_to)
    if grant is None and not context.grants.from_before(context.reply_to):
        raise Invalid(409, f"event {context.reply_to} of agent {agent} asks for no answer: "
                           "reply_to names the event a message answers")
    if isinstance(message, msg.Report):
        if grant is not None and grant.kind is not msg.Finish:
            raise Invalid(409, f"event {context.reply_to} is not the end of the run: a "
                               "report answers a Finish")
        until = context.grants.final_stop(agent, context.reply_to)
        if until is None:  # an event of an earlier process, before the run had ended
            most = steps.steps_by(plan.horizon)
            if message.steps > most:
                raise Invalid(409, f"agent {agent} can make at most {most} steps, not "
                                   f"{message.steps}")
        elif message.steps != steps.steps_by(until):
            raise Invalid(409, f"agent {agent} completed {steps.steps_by(until)} "
                               f"steps by the end of the run, not {message.steps}")
        if message.triggers > message.steps:
            raise Invalid(409, f"{message.triggers} triggers but {message.steps} steps")
        return
    epoch = message.epoch
    times = context.log.times
    if epoch >= len(times):
        raise Invalid(409, "the run has not started: no policy was sent yet")
    # every step of an epoch completes after T_k - latency (no agent stops before it)
    lower = times[epoch] - plan.latency
    lower -= 1e-9 * (1.0 + abs(lower))
    expected = {msg.Progress: (msg.Advance,), msg.SyncRequest: (msg.Pause, msg.Finish),
                msg.Counts: (msg.Pause, msg.Advance)}[type(message)]
    if grant is not None and (grant.kind not in expected or grant.epoch not in (epoch, None)
                              or (
            grant.kind is msg.Advance and grant.upload != isinstance(message, msg.Counts))):
        raise Invalid(409, f"event {context.reply_to} of agent {agent} does not ask for "
                           f"a {type(message).__name__} of epoch {epoch}")
    upper = plan.horizon if grant is None else grant.until
    exact = grant is not None and context.grants.exact(epoch)
    final = (context.grants.final_stop(agent, context.reply_to)
             if isinstance(message, msg.SyncRequest) else None)
    if final is not None:
        # It answers a Finish (of this process, or of an earlier one once the run had
        # ended): the agent's kept trigger lies by its final stop, whatever the epoch.
        upper, exact = final, True
    if isinstance(message, msg.Counts):
        previous = 0.0 if epoch == 0 else context.grants.cut(agent, epoch - 1)
        if grant is not None and previous is not None:
            made = steps.steps_by(grant.until) - steps.steps_by(previous)
            check_counts(message, plan.n_states, plan.n_actions, exact_steps=made)
        else:
            most = steps.steps_by(upper) - steps.steps_by(lower, strict=True)
            check_counts(message, plan.n_states, plan.n_actions, max_steps=most)
        return
    trigger = message.trigger if isinstance(message, msg.Progress) else message.time
    if trigger is not None:
        _check_completion(steps, agent, trigger, lower, upper if exact else plan.horizon,
                          "trigger")
        if message.time != trigger:
            raise Invalid(409, f"time {message.time} is not the trigger {trigger}")
    elif exact and message.time != steps.time_of(steps.steps_by(upper)):
        raise Invalid(409, f"agent {agent} is at time "
                           f"{steps.time_of(steps.steps_by(upper))} after an advance to "
                           f"{upper}, not {message.time}")
    if isinstance(message, msg.Progress) and message.times is not None:
        _check_step_list(message, context, steps, lower,
                         upper if exact else plan.horizon, exact=exact)


def _check_completion(steps: StepBound, agent: int, time: float, lower: float,
                      upper: float, name: str) -> None:
    """``time`` must be the completion of one of the agent's steps inside the window."""
    if not lower < time <= upper:
        raise Invalid(409, f"{name} {time} is outside this epoch's window ({lower}, {upper}]")
    n = steps.steps_by(time)
    if steps.time_of(n) != time:
        raise Invalid(409, f"{name} {time} is not the completion time of a step of agent "
                           f"{agent}")


def _check_step_list(message: msg.Progress, context: Context, steps: StepBound,
                     lower: float, upper: float, exact: bool) -> None:
    """mod-UCRL2: the reported steps are the agent's consecutive ones, at their exact
    times, inside the window (up to its end when ``exact``), each with the epoch's
    policy."""
    times, pairs = message.times, message.pairs
    if not times or pairs is None:  # pairs come with times (check_steps_reported)
        return
    first = steps.steps_by(times[0], strict=True) + 1
    last = first + len(times) - 1
    end = steps.steps_by(upper)
    if times[0] <= lower or times[-1] > upper or last > end or (exact and last != end):
        raise Invalid(409, f"{len(times)} steps from time {times[0]} to {times[-1]} do not "
                           f"fit this epoch's window ({lower}, {upper}]")
    if steps.times(first, last).tolist() != list(times):
        raise Invalid(409, f"times are not the completion times of agent "
                           f"{message.agent}'s steps {first}..{last}")
    policy = context.log.policies[message.epoch]
    for k, (s, a) in enumerate(pairs):
        if policy[s] != a:
            raise Invalid(409, f"pairs[{k}] = {[s, a]} does not follow epoch "
                               f"{message.epoch}'s policy (action {int(policy[s])} at {s})")


ROUTES = {"progress": msg.Progress, "sync": msg.SyncRequest, "counts": msg.Counts,
          "report": msg.Report}
"""The message route of each agent message type."""


def openapi(plan: RunPlan | None = None, max_poll: float = 60.0) -> dict:
    """The OpenAPI 3 document of the API (schemas generated from the code's types), with
    the bounds of ``plan``'s run (agent ids, states, actions, horizon) when given."""
    from actorrl.runtime.transport.http import Event

    types = [JoinRequest, JoinResponse, Ack, EventList, PolicyView, Status, Metrics, Error,
             Event, msg.AgentState, *ROUTES.values()]
    refs, components = msgspec.json.schema_components(
        types, ref_template="#/components/schemas/{name}")
    ref = dict(zip([t.__name__ for t in types], refs, strict=True))
    agent_schema = {"type": "integer", "minimum": 0, "maximum": msg.MAX_INT}
    if plan is not None:
        agent_schema["maximum"] = plan.agents - 1
        _bound_messages(components, plan)
    components["JoinRequest"]["properties"]["agent"] = {"anyOf": [agent_schema,
                                                                  {"type": "null"}]}
    for kind in ROUTES.values():
        upload = kind is msg.Counts  # an upload carries the agent's position after it
        components[f"{kind.__name__}Envelope"] = {
            "title": f"{kind.__name__}Envelope",
            "description": f"Agent `agent`'s {kind.__name__} message and the number of the "
                           "event it answers" + (", with the agent's position after the "
                                                 "upload (`state`)." if upload else "."),
            "type": "object", "additionalProperties": False,
            "required": ["agent", "reply_to", "message", *(["state"] if upload else [])],
            "properties": {"agent": agent_schema,
                           "reply_to": {"type": "integer", "minimum": 0,
                                        "maximum": msg.MAX_INT},
                           "message": ref[kind.__name__],
                           **({"state": ref["AgentState"]} if upload else {})}}

    def body(schema: dict) -> dict:
        return {"required": True, "content": {"application/json": {"schema": schema}}}

    def reply(name: str, description: str) -> dict:
        return {"description": description,
                "content": {"application/json": {"schema": ref[name]}}}

    errors = {str(code): reply("Error", text) for code, text in [
        (400, "malformed JSON, or a WebSocket route without a WebSocket upgrade"),
        (401, "no bearer token"), (403, "wrong bearer token"),
        (409, "conflict with the run's state: not joined, lost, fleet full, a future epoch, "
              "an event that asks for no such answer, more steps than the agent can have "
              "made, counts inconsistent with each other"),
        (413, "body too large"), (422, "does not match this document's schema"),
        (429, "too many concurrent long polls or WebSockets of the agent, or join "
              "attempts")]}
    # aiohttp's HTTP parser answers a request it cannot read (a request line or a header
    # over MAX_LINE bytes, broken HTTP) itself, in plain text, before any route sees it.
    errors["400"]["description"] += ("; in plain text: a request the HTTP parser cannot "
                                     f"read (request line or a header over {MAX_LINE} bytes)")
    errors["400"]["content"]["text/plain"] = {"schema": {"type": "string"}}
    agent_param = {"name": "agent", "in": "query", "required": True, "schema": agent_schema}
    key_header = {"name": "X-Agent-Key", "in": "header", "required": True,
                  "description": "the key the agent's join returned (reconnecting joins "
                                 "send it too)", "schema": {"type": "string"}}
    after_param = {"name": "after", "in": "query", "required": False,
                   "description": "the number of the last event received (at most the "
                                  "last event of the agent's log)",
                   "schema": {"type": "integer", "minimum": 0, "maximum": msg.MAX_INT}}
    ws_headers = [{"name": name, "in": "header", "required": True, "schema": schema}
                  for name, schema in [
                      ("Upgrade", {"type": "string", "enum": ["websocket"]}),
                      ("Connection", {"type": "string", "enum": ["Upgrade"]}),
                      ("Sec-WebSocket-Version", {"type": "string", "enum": ["13"]}),
                      ("Sec-WebSocket-Key",
                       {"type": "string", "pattern": "^[A-Za-z0-9+/]{21}[AQgw]==$"})]]
    paths = {
        "/v1/join": {"post": {"summary": "Join the fleet (or rejoin with an agent id)",
                              "parameters": [{**key_header, "required": False}],
                              "requestBody": body(ref["JoinRequest"]),
                              "responses": {"200": reply("JoinResponse", "agent id and plan"),
                                            **errors}}},
        "/v1/events": {"get": {"summary": "Long-poll the agent's events after a number",
                               "parameters": [agent_param, after_param, key_header,
                                              {"name": "timeout", "in": "query",
                                               "schema": {"type": "number", "minimum": 0,
                                                          "maximum": max_poll,
                                                          "default": min(25.0, max_poll)}}],
                               "responses": {"200": reply("EventList", "events"), **errors}}},
        "/v1/ws": {"get": {"summary": "WebSocket pushing the agent's events (Event frames)",
                           "parameters": [agent_param, after_param, key_header,
                                          *ws_headers],
                           "responses": {"101": {"description": "switching protocols"},
                                         **errors}}},
        "/v1/policy": {"get": {"summary": "The current epoch's policy and N",
                               "responses": {"200": reply("PolicyView", "policy"), **errors}}},
        "/v1/status": {"get": {"summary": "The run's state",
                               "responses": {"200": reply("Status", "status"), **errors}}},
        "/v1/metrics": {"get": {"summary": "Rounds, messages, bytes, round seconds and "
                                           "per-agent last seen",
                                "responses": {"200": reply("Metrics", "metrics"), **errors}}},
        "/v1/openapi.json": {"get": {"summary": "This document", "security": [],
                                     "responses": {"200": {
                                         "description": "OpenAPI 3",
                                         "content": {"application/json": {
                                             "schema": {"type": "object"}}}}}}},
    }
    for path, kind in ROUTES.items():
        name = kind.__name__
        paths[f"/v1/{path}"] = {"post": {
            "summary": f"Send a {name} message (an envelope naming the event it answers)",
            "parameters": [key_header],
            "requestBody": body({"$ref": f"#/components/schemas/{name}Envelope"}),
            "responses": {"200": reply("Ack", "accepted (or a duplicate, ignored)"), **errors}}}
    return {
        "openapi": "3.1.0",
        "info": {"title": "actorrl coordinator", "version": VERSION},
        "components": {"schemas": components,
                       "securitySchemes": {"bearer": {"type": "http", "scheme": "bearer"}}},
        "security": [{"bearer": []}],
        "paths": paths,
    }


def _bound_messages(components: dict, plan: RunPlan) -> None:
    """Put the run's bounds into the agent messages' schemas (ids, indices, times)."""
    def cap(schema: dict, maximum: float) -> None:
        for option in schema.get("anyOf", [schema]):
            if option.get("type") in ("integer", "number"):
                option["maximum"] = maximum

    last_state, last_action = plan.n_states - 1, plan.n_actions - 1
    for name in ("Progress", "SyncRequest", "Counts", "Report"):
        properties = components[name]["properties"]
        cap(properties["agent"], plan.agents - 1)
        for field in ("time", "trigger"):
            if field in properties:
                cap(properties[field], plan.horizon)
    progress = components["Progress"]["properties"]
    cap(progress["times"]["anyOf"][0]["items"], plan.horizon)
    pairs = progress["pairs"]["anyOf"][0]["items"]["prefixItems"]
    for item, top in zip(pairs, (last_state, last_action), strict=True):
        cap(item, top)
    counts = components["Counts"]["properties"]
    for item, top in zip(counts["transitions"]["items"]["prefixItems"][:3],
                         (last_state, last_action, last_state), strict=True):
        cap(item, top)
    for item, top in zip(counts["pairs"]["items"]["prefixItems"], (last_state, last_action),
                         strict=True):
        cap(item, top)
    report = components["Report"]["properties"]
    for field in ("regret", "pseudo_regret"):
        report[field]["minItems"] = report[field]["maxItems"] = len(plan.checkpoints)
