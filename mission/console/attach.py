"""``uav-hunt console --attach``: watch a running ground station, read-only, from zenoh alone.

A ground station (``uav-hunt run`` or the console, over MAVLink) publishes its state under
``hunt/<arena>/gcs/...`` (:mod:`protocol.gcs_state`, :class:`gcs.publication.StatePublisher`)
and holds the token ``hunt/<arena>/alive/gcs/<id>``. :class:`GcsWatcher` subscribes to both
(and asks the ground station's queryable for its latest state when it appears);
:class:`AttachApp` draws what it holds with the console's widgets at :data:`REDRAW_HZ`. No
backend, no vehicle link: nothing a watcher does reaches the vehicles; every command but
``quit``, ``detail`` and ``help`` is refused with one line. Several watchers at once are
several zenoh subscribers.
"""

from __future__ import annotations

import logging
import threading
from collections import deque
from dataclasses import dataclass

import zenoh
from rich.text import Text
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.widgets import Footer, Input, RichLog, Static

from mission.console.app import ConsoleApp, DetailScreen
from mission.console.mirror import LEVEL_STYLE, Trails, view_from_payloads
from mission.console.state import ConsoleView
from mission.console.widgets import FleetTable, HuntPanel, MapView, main_screen
from protocol import keys
from protocol.gcs_state import FleetStatus, GcsEvent, GcsEvents, GcsPlan, GcsStatus, decode_gcs
from protocol.payloads import PayloadError
from protocol.zenoh_session import (
    RejectLog,
    ZenohOptions,
    close_quietly,
    open_session,
    undeclare_quietly,
)

log = logging.getLogger(__name__)

REDRAW_HZ = 5.0
QUERY_TIMEOUT_S = 2.0
DISCOVER_TIMEOUT_S = 1.5

_TYPES: dict[str, type] = {
    keys.GCS_STATUS: GcsStatus,
    keys.GCS_VEHICLES: FleetStatus,
    keys.GCS_PLAN: GcsPlan,
    keys.GCS_EVENTS: GcsEvents,
}


@dataclass(frozen=True)
class WatchState:
    """One look at what a watcher knows (immutable: the App draws it)."""

    arena: str
    alive: tuple[str, ...]  # ground station ids whose token is up
    ever_alive: bool
    status: GcsStatus | None
    fleet: FleetStatus | None
    plan: GcsPlan | None
    events: tuple[GcsEvent, ...]  # new since the last look

    @property
    def line(self) -> str:
        """What the message line says about the ground station."""
        if self.alive:
            return f"attached to {self.arena} (ground station {', '.join(self.alive)})"
        if self.ever_alive:
            return "ground station gone"
        return f"waiting for a ground station on {self.arena}"


class GcsWatcher:
    """A ground station's state, as zenoh brings it (callbacks on zenoh's threads)."""

    def __init__(self, session: zenoh.Session, arena: str) -> None:
        self.arena = keys.validate_arena(arena)
        self._session = session
        self._lock = threading.Lock()
        self._status: GcsStatus | None = None
        self._fleet: FleetStatus | None = None
        self._plan: GcsPlan | None = None
        self._events: deque[GcsEvent] = deque(maxlen=2000)
        self._last_seq = -1
        self._alive: set[str] = set()
        self._ever = False
        self.trails = Trails()
        self.rejects = RejectLog(log)
        self._entities = [
            session.declare_subscriber(keys.gcs_selector(arena), self._on_sample),
            session.liveliness().declare_subscriber(
                keys.alive_selector(arena, keys.ROLE_GCS), self._on_alive, history=True
            ),
        ]

    def _ingest(self, key: str, data: bytes) -> None:
        parsed = keys.parse_key(key)
        if parsed is None or parsed.kind != "gcs" or parsed.arena != self.arena:
            return
        try:
            value = decode_gcs(data, _TYPES[parsed.ident])
        except PayloadError as e:
            self.rejects.reject(key, e)
            return
        with self._lock:
            if isinstance(value, GcsStatus):
                if self._status is None or value.t >= self._status.t or not self._alive:
                    self._status = value
            elif isinstance(value, FleetStatus):
                if self._fleet is None or value.t >= self._fleet.t or not self._alive:
                    self._fleet = value
            elif isinstance(value, GcsPlan):
                self._plan = value
            else:
                for e in value.events:
                    if e.seq > self._last_seq:
                        self._events.append(e)
                        self._last_seq = e.seq

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            if sample.kind == zenoh.SampleKind.PUT:
                self._ingest(str(sample.key_expr), sample.payload.to_bytes())
        except Exception:  # noqa: BLE001 - never let a bad sample kill zenoh's thread
            log.exception("watcher: unexpected error handling a sample")

    def _on_reply(self, reply: zenoh.Reply) -> None:
        try:
            sample = reply.ok
            if sample is not None:
                self._ingest(str(sample.key_expr), sample.payload.to_bytes())
        except Exception:  # noqa: BLE001
            log.exception("watcher: unexpected error handling a reply")

    def _on_alive(self, sample: zenoh.Sample) -> None:
        try:
            parsed = keys.parse_key(str(sample.key_expr))
            if parsed is None or parsed.kind != "alive":
                return
            with self._lock:
                if sample.kind == zenoh.SampleKind.PUT:
                    if not self._alive:
                        self._last_seq = -1  # a new ground station counts its events anew
                    self._alive.add(parsed.ident)
                    self._ever = True
                    ask = True
                else:
                    self._alive.discard(parsed.ident)
                    ask = False
            if ask:  # its latest state now, not at its next publication
                self._session.get(keys.gcs_selector(self.arena),
                                  zenoh.handlers.Callback(self._on_reply),
                                  timeout=QUERY_TIMEOUT_S)
        except Exception:  # noqa: BLE001
            log.exception("watcher: unexpected error handling a token")

    def snapshot(self) -> WatchState:
        """What is known now, and the events since the last snapshot."""
        with self._lock:
            events = tuple(self._events)
            self._events.clear()
            state = WatchState(self.arena, tuple(sorted(self._alive)), self._ever,
                               self._status, self._fleet, self._plan, events)
        self.trails.update(state.status, state.fleet)
        return state

    def close(self) -> None:
        undeclare_quietly(self._entities)


def discover_arenas(session: zenoh.Session, timeout_s: float = DISCOVER_TIMEOUT_S) -> list[str]:
    """The arenas with a ground station up now (their liveliness tokens)."""
    found: set[str] = set()
    for reply in session.liveliness().get(f"{keys.ROOT}/*/alive/{keys.ROLE_GCS}/*",
                                          timeout=timeout_s):
        sample = reply.ok
        parsed = keys.parse_key(str(sample.key_expr)) if sample is not None else None
        if parsed is not None and parsed.kind == "alive":
            found.add(parsed.arena)
    return sorted(found)


class WatchDetailScreen(DetailScreen):
    """One vehicle's telemetry as the ground station publishes it (no parameters here)."""

    def compose(self) -> ComposeResult:
        yield Static(id="telemetry")
        yield Static("read-only: parameters are the ground station's (Esc goes back)",
                     id="readonly")
        yield Footer()

    def action_focus_param(self) -> None:
        app: AttachApp = self.app  # type: ignore[assignment]
        app.message(app.refusal)


class AttachApp(App):
    """A read-only console of the ground station of one arena."""

    TITLE = "uav-hunt console --attach"
    CSS = ConsoleApp.CSS
    BINDINGS = [
        Binding("colon", "command_line", "command", key_display=":"),
        Binding("d", "detail", "detail"),
        Binding("q", "quit_watch", "quit"),
        Binding("escape", "close_command_line", show=False),
    ]

    def __init__(
        self,
        arena: str,
        zenoh_options: ZenohOptions | None = None,
        *,
        session: zenoh.Session | None = None,
    ) -> None:
        super().__init__()
        self.arena = keys.validate_arena(arena)
        self.zenoh_options = zenoh_options or ZenohOptions()
        self._session = session
        self._own_session = session is None
        self.watcher: GcsWatcher | None = None
        self.state: WatchState | None = None
        self.last_view: ConsoleView | None = None
        self.messages: list[str] = []
        self.refusal = f"read-only: attached to {self.arena}"

    def compose(self) -> ComposeResult:
        yield from main_screen("quit, detail [ID], help (read-only; Esc closes)")

    def on_mount(self) -> None:
        self.sub_title = f"watching {self.arena} (read-only)"
        self.fleet = self.query_one(FleetTable)
        self.map_view = self.query_one(MapView)
        self.hunt_panel = self.query_one(HuntPanel)
        self.event_log = self.query_one("#log", RichLog)
        self.message_line = self.query_one("#message", Static)
        self.command_input = self.query_one("#cmdline", Input)
        if self._session is None:
            try:
                self._session = open_session(self.zenoh_options)
            except Exception as e:  # noqa: BLE001 - one line, never a traceback
                self.exit(return_code=2, message=f"uav-hunt console --attach: error: {e}")
                return
        self.watcher = GcsWatcher(self._session, self.arena)
        self.refresh_view()
        self.set_interval(1.0 / REDRAW_HZ, self.refresh_view)

    # ---- redraw ---------------------------------------------------------------------------
    def refresh_view(self) -> None:
        if self.watcher is None:
            return
        state = self.watcher.snapshot()
        if self.state is None or state.line != self.state.line:
            self.message_line.update(state.line)
            style = "bold red" if state.line == "ground station gone" else "bold"
            self.event_log.write(Text(state.line, style=style))
        self.state = state
        for e in state.events:
            self.event_log.write(Text(e.text, style=LEVEL_STYLE.get(e.level, "")))
        if state.status is None or state.fleet is None:
            return
        view = view_from_payloads(state.status, state.fleet, state.plan, self.watcher.trails)
        self.last_view = view
        self.fleet.show(view.rows)
        self.map_view.show(view.map)
        self.hunt_panel.show(view.hunt)

    def message(self, text: str) -> None:
        self.messages.append(text)
        self.message_line.update(text)
        self.event_log.write(Text(text, style="yellow"))

    # ---- commands -------------------------------------------------------------------------
    def action_command_line(self) -> None:
        self.command_input.add_class("open")
        self.command_input.value = ""
        self.command_input.focus()

    def action_close_command_line(self) -> None:
        self.command_input.remove_class("open")
        self.fleet.focus()

    def action_detail(self) -> None:
        self.run_command("detail")

    def action_quit_watch(self) -> None:
        self.run_command("quit")

    def on_input_submitted(self, event: Input.Submitted) -> None:
        text = event.value.strip()
        event.input.value = ""
        self.action_close_command_line()
        if text:
            self.run_command(text)

    def run_command(self, text: str) -> None:
        """quit, detail [ID] and help; anything else is refused in one line."""
        words = text.split()
        name = words[0].lower() if words else ""
        if name in ("quit", "q", "exit"):
            self.exit(return_code=0)
        elif name == "detail":
            sysid = None
            if len(words) > 1 and words[1].isdigit():
                sysid = int(words[1])
            elif self.fleet.selected_sysid is not None:
                sysid = self.fleet.selected_sysid
            if sysid is None:
                self.message("detail: no vehicle selected (give an id)")
            else:
                self.push_screen(WatchDetailScreen(sysid))
        elif name == "help":
            self.event_log.write(Text(f"{self.refusal}: quit, detail [ID], help", style=""))
        else:
            self.message(self.refusal)

    async def on_unmount(self) -> None:
        if self.watcher is not None:
            self.watcher.close()
        if self._own_session:
            close_quietly(self._session)


def run_attach(arena: str | None, zenoh_options: ZenohOptions) -> int:
    """Watch the ground station of ``arena`` (None: the only one up) until quit; exit code."""
    from mission.errors import UserError

    if arena is None:
        session = open_session(zenoh_options)
        try:
            arenas = discover_arenas(session)
        finally:
            close_quietly(session)
        if len(arenas) != 1:
            found = f"ground stations on {', '.join(arenas)}" if arenas else "no ground station"
            raise UserError(f"--attach: {found} on this zenoh network: give --arena A")
        arena = arenas[0]
    app = AttachApp(arena, zenoh_options)
    app.run()
    return app.return_code or 0


__all__ = ["AttachApp", "GcsWatcher", "WatchState", "discover_arenas", "run_attach"]
