"""The operator console: a textual App on top of :class:`~mission.console.session.ConsoleSession`.

Layout: the fleet table on top; the map (top and side view) beside the hunt panel; the event
log; the command line (press ``:``) and the footer with the key bindings.

The ground station (the session: backend, missions, idle clock) runs on its own loop, in a
process of its own for MAVLink vehicles or a thread for in-process ones
(:func:`~mission.console.session.open_gcs`); this App never calls the backend. It shows
the views the GCS publishes (checked at :data:`POLL_HZ`, the map redrawn at most at
:data:`MAP_HZ`) and sends the operator's commands in, awaiting their
outcome on its own loop, so a repaint never delays a setpoint and a slow command never
freezes the screen.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections import deque
from functools import partial

from rich.text import Text
from textual import on, work
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.command import DiscoveryHit, Hit, Hits, Provider
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen, Screen
from textual.widgets import Button, Footer, Input, Label, RichLog, Static

from mission.console.commands import (
    COMMAND_NAMES,
    HELP,
    USAGE,
    DetailAction,
    MissionAction,
    ParamAction,
    ParseError,
    VehicleAction,
    parse,
)
from mission.console.session import ConsoleSession, GcsDown, GcsHost, open_gcs
from mission.console.state import ConsoleView
from mission.console.widgets import FleetTable, HuntPanel, MapView, hunt_text, main_screen
from mission.run import RunOptions
from mission.scenario import Scenario
from mission.strategies import AVAILABLE as STRATEGIES

POLL_HZ = 20.0  # how often the UI looks for a new view (the GCS publishes at 10 Hz)
REDRAW_HZ = 5.0  # the detail view's redraws (the main screen redraws on every new view)
MAP_HZ = 5.0  # at most this many map redraws per second (the map is the costliest to draw)


class ConfirmScreen(ModalScreen[bool]):
    """Yes / no, for commands that cannot be undone (kill)."""

    BINDINGS = [Binding("y", "answer(True)", "yes"), Binding("n,escape", "answer(False)", "no")]

    def __init__(self, question: str) -> None:
        super().__init__()
        self.question = question

    def compose(self) -> ComposeResult:
        with Vertical(id="dialog"):
            yield Label(self.question, id="question")
            with Horizontal(id="buttons"):
                yield Button("Yes (y)", variant="error", id="yes")
                yield Button("No (n)", variant="primary", id="no")

    def action_answer(self, yes: bool) -> None:
        self.dismiss(yes)

    @on(Button.Pressed)
    def pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "yes")


class QuitScreen(ModalScreen[str]):
    """Vehicles are in the air: land them all, leave them, or stay."""

    BINDINGS = [
        Binding("l", "answer('land')", "land all"),
        Binding("v", "answer('leave')", "leave them"),
        Binding("c,escape", "answer('cancel')", "cancel"),
    ]

    def compose(self) -> ComposeResult:
        with Vertical(id="dialog"):
            yield Label("Vehicles are in the air. Quit how?", id="question")
            with Horizontal(id="buttons"):
                yield Button("Land all (l)", variant="warning", id="land")
                yield Button("Leave them (v)", variant="error", id="leave")
                yield Button("Cancel (c)", variant="primary", id="cancel")

    def action_answer(self, choice: str) -> None:
        self.dismiss(choice)

    @on(Button.Pressed)
    def pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id or "cancel")


class DetailScreen(Screen):
    """One vehicle: its telemetry, and its parameters read (or set) on demand."""

    BINDINGS = [Binding("escape", "app.pop_screen", "back"), Binding("colon", "focus_param", ":")]

    def __init__(self, sysid: int) -> None:
        super().__init__()
        self.sysid = sysid

    def compose(self) -> ComposeResult:
        yield Static(id="telemetry")
        yield Input(placeholder="param NAME [VALUE]   (Enter reads it, or sets it and reads "
                    "it back; Esc goes back)", id="param-line")
        yield RichLog(id="param-log", markup=False, wrap=True)
        yield Footer()

    def on_mount(self) -> None:
        self.refresh_view()
        self.set_interval(1.0 / REDRAW_HZ, self.refresh_view)

    def action_focus_param(self) -> None:
        self.query_one("#param-line", Input).focus()

    def refresh_view(self) -> None:
        app: ConsoleApp = self.app  # type: ignore[assignment]
        view = app.last_view
        if view is None:
            return
        row = next((r for r in view.rows if r.sysid == self.sysid), None)
        t = Text(f"vehicle {self.sysid}\n\n", style="bold")
        if row is not None:
            def kv(k: str, v: str) -> None:
                t.append(f"{k:<20}", style="dim")
                t.append(v + "\n")

            age = "-" if row.heartbeat_age_s is None else f"{row.heartbeat_age_s:.1f}"
            kv("link", f"{row.link} (last heartbeat {age} s ago)")
            kv("mode", row.mode)
            kv("armed", "yes" if row.armed else "no")
            kv("landed state", row.landed)
            pos = "-" if row.position is None else "({:.2f}, {:.2f}, {:.2f}) m ENU".format(
                *row.position)
            kv("position", pos)
            kv("speed", "-" if row.speed is None else f"{row.speed:.2f} m/s")
            kv("battery", "-" if row.battery is None else f"{row.battery:.1%}")
            kv("to its vertex", "-" if row.vertex_distance is None
               else f"{row.vertex_distance:.2f} m")
            kv("downwash exposure", "-" if row.downwash_s is None
               else f"{row.downwash_s:.1f} s (simulation truth)")
            kv("warnings", ", ".join(row.warnings) or "none")
        t.append("\nhunt\n", style="bold")
        t.append_text(hunt_text(view.hunt))
        self.query_one("#telemetry", Static).update(t)

    @on(Input.Submitted, "#param-line")
    async def param_line(self, event: Input.Submitted) -> None:
        app: ConsoleApp = self.app  # type: ignore[assignment]
        text = event.value.strip()
        event.input.value = ""
        log = self.query_one("#param-log", RichLog)
        if not text:
            return
        if not text.lower().startswith("param"):
            text = "param " + text
        try:
            action = parse(text, app.scenario.sysids)
        except ParseError as e:
            log.write(Text(str(e), style="red"))
            return
        if not isinstance(action, ParamAction):
            log.write(Text("here: param NAME [VALUE]", style="red"))
            return
        action = ParamAction(action.name, action.value, self.sysid)
        try:
            value = await app.gcs.call("param", action, self.sysid)
        except GcsDown as e:
            log.write(Text(str(e), style="red"))
            return
        finally:
            app.show_lines()
        if value is None:
            log.write(Text(f"{action.name}: refused (see the event log)", style="red"))
        elif action.value is None:
            log.write(Text(f"{action.name} = {value:g}", style="green"))
        else:
            log.write(Text(f"{action.name} set {action.value:g}, read back {value:g}",
                           style="green"))


class ConsoleCommands(Provider):
    """The command line's commands in textual's command palette."""

    async def discover(self) -> Hits:
        app: ConsoleApp = self.app  # type: ignore[assignment]
        for name in COMMAND_NAMES:
            yield DiscoveryHit(USAGE[name], partial(app.palette_command, name), help=HELP[name])

    async def search(self, query: str) -> Hits:
        app: ConsoleApp = self.app  # type: ignore[assignment]
        matcher = self.matcher(query)
        for name in COMMAND_NAMES:
            score = matcher.match(USAGE[name])
            if score > 0:
                yield Hit(score, matcher.highlight(USAGE[name]),
                          partial(app.palette_command, name), help=HELP[name])


class ConsoleApp(App):
    """The operator console of one scenario's fleet."""

    TITLE = "uav-hunt console"
    COMMANDS = App.COMMANDS | {ConsoleCommands}
    CSS = """
    Screen { layout: vertical; }
    #fleet { height: auto; max-height: 14; }
    #middle { height: 1fr; min-height: 12; }
    #map { width: 1fr; height: 100%; }
    #hunt { width: 44; height: 100%; border-left: solid $primary; padding: 0 1; }
    #log { height: 9; border-top: solid $primary; }
    #cmdline { dock: bottom; display: none; }
    #cmdline.open { display: block; }
    #message { height: 1; color: $warning; }
    ConfirmScreen, QuitScreen { align: center middle; }
    #dialog { width: 64; height: auto; border: thick $warning; background: $surface;
              padding: 1 2; }
    #buttons { height: auto; margin-top: 1; }
    #buttons Button { margin-right: 1; }
    DetailScreen #telemetry { height: auto; padding: 1 2; }
    DetailScreen #param-log { height: 1fr; }
    """
    BINDINGS = [
        Binding("colon", "command_line", "command", key_display=":"),
        Binding("s", "run('start')", "start"),
        Binding("h", "run('hold')", "hold"),
        Binding("L", "run('land all')", "land all"),
        Binding("d", "detail", "detail"),
        Binding("q", "request_quit", "quit"),
        Binding("escape", "close_command_line", show=False),
    ]

    def __init__(
        self,
        scenario: Scenario,
        options: RunOptions,
        *,
        pace: float | None = None,
        idle_clock: bool = True,
        idle_speed: float | None = None,
        backend=None,
        gcs: GcsHost | None = None,
    ) -> None:
        """``backend``: fly this one instead of opening the scenario's. ``gcs``: show (and
        command) a ground station that is already running, whose owner stops it (the
        benchmark); by default the console starts its own and stops it when it ends."""
        super().__init__()
        self.scenario = scenario
        self.options = options
        self.pace = pace
        self.idle_clock = idle_clock
        self.idle_speed = idle_speed
        self._given_backend = backend
        self._owns_gcs = gcs is None
        if gcs is None:
            gcs = open_gcs(scenario, options, backend)
        self.gcs: GcsHost = gcs
        # the session itself when it runs in this process (a thread; tests look into it)
        self.session: ConsoleSession | None = getattr(gcs, "session", None)
        self.last_view: ConsoleView | None = None
        self.ready = asyncio.Event()
        self.redraw_times: deque[float] = deque(maxlen=200)
        self.report: dict | None = None
        self.messages: list[str] = []  # what went to the one-line message area
        self._shown_seq = 0
        self._map_at = -math.inf
        self._quitting = False

    # ---- layout ---------------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        yield from main_screen("command (help lists them; Esc closes)")

    def on_mount(self) -> None:
        self.sub_title = f"{self.scenario.name} ({self.options.mode})"
        # The main screen's widgets, kept: timers also fire while a modal or the detail
        # view is on top, where a query would find nothing.
        self.fleet = self.query_one(FleetTable)
        self.map_view = self.query_one(MapView)
        self.hunt_panel = self.query_one(HuntPanel)
        self.event_log = self.query_one("#log", RichLog)
        self.message_line = self.query_one("#message", Static)
        self.command_input = self.query_one("#cmdline", Input)
        loop = asyncio.get_running_loop()
        # told from the GCS thread, which must not wait for the UI: posted to this loop
        def stopped(error: BaseException | None) -> None:
            loop.call_soon_threadsafe(self._gcs_stopped, error)

        self.gcs.on_stop = stopped
        if not self.gcs.running:
            self.gcs.start()
        self.open_backend()

    @work(exclusive=True, group="open")
    async def open_backend(self) -> None:
        self._say(f"opening {self.scenario.name}: {self.scenario.vehicles.count} vehicles, "
                  f"{self.options.mode}; nothing flies until you say so (`start`)", "bold")
        try:
            if not self.gcs.status.opened:
                await self.gcs.call("open", self._given_backend, pace=self.pace,
                                    idle_speed=self.idle_speed, idle_clock=self.idle_clock)
        except Exception as e:  # could not start: say so and leave
            self.show_lines()
            self._say(f"could not open the backend: {e}", "red")
            self.exit(return_code=2, message=f"uav-hunt console: error: {e}")
            return
        while self.gcs.seq == 0 and self.gcs.running:  # the first view
            await asyncio.sleep(0.02)
        self.refresh_view()
        self.fleet.focus()
        self.set_interval(1.0 / POLL_HZ, self.refresh_view)
        self.ready.set()

    # ---- redraw ---------------------------------------------------------------------------
    def _say(self, text: str, style: str = "") -> None:
        # a line of the console's own: `console --attach` watchers get it through the GCS
        # (the session's lines are mirrored where they are said, see show_lines)
        self.gcs.mirror(text, style)
        self._write_log(text, style)

    def _write_log(self, text: str, style: str = "") -> None:
        log = getattr(self, "event_log", None)
        if log is not None:
            log.write(Text(text, style=style))

    def show_lines(self) -> None:
        """The lines the GCS said since the last look, into the event log (the GCS has
        mirrored them to watchers already)."""
        for text, style in self.gcs.take_lines():
            self._write_log(text, style)

    def refresh_view(self) -> None:
        """Show the GCS's latest view, if it published a new one (cheap when it did not)."""
        self.show_lines()
        view, seq = self.gcs.view, self.gcs.seq
        if view is None or seq == self._shown_seq:
            return
        self._shown_seq = seq
        self.last_view = view
        now = time.monotonic()
        self.fleet.show(view.rows)  # only the cells that changed
        if now - self._map_at >= 1.0 / MAP_HZ:
            self._map_at = now
            self.map_view.show(view.map)
        self.hunt_panel.show(view.hunt)
        self.redraw_times.append(now)

    def redraw_rate_hz(self) -> float:
        t = list(self.redraw_times)
        return (len(t) - 1) / (t[-1] - t[0]) if len(t) >= 2 and t[-1] > t[0] else 0.0

    def message(self, text: str) -> None:
        self.messages.append(text)
        self.message_line.update(text)
        self._say(text, "yellow")

    # ---- the command line -----------------------------------------------------------------
    def action_command_line(self, prefill: str = "") -> None:
        line = self.command_input
        line.add_class("open")
        line.value = prefill
        line.cursor_position = len(prefill)
        line.focus()

    def action_close_command_line(self) -> None:
        self.command_input.remove_class("open")
        self.fleet.focus()

    def palette_command(self, name: str) -> None:
        if USAGE[name] == name:  # no arguments: run it
            self.run_command(name)
        else:
            self.action_command_line(name + " ")

    @on(Input.Submitted, "#cmdline")
    def submitted(self, event: Input.Submitted) -> None:
        text = event.value.strip()
        event.input.value = ""
        self.action_close_command_line()
        if text:
            self.run_command(text)

    @property
    def selected(self) -> int | None:
        return self.fleet.selected_sysid

    def action_run(self, text: str) -> None:
        self.run_command(text)

    def action_detail(self) -> None:
        self.run_command("detail")

    def action_request_quit(self) -> None:
        self.run_command("quit")

    @work(group="commands")
    async def run_command(self, text: str) -> None:
        """Parse and run one command line; a typo is a one-line message, never a traceback."""
        await self.ready.wait()
        try:
            action = parse(text, self.scenario.sysids, STRATEGIES)
        except ParseError as e:
            self.message(str(e))
            return
        self.message_line.update("")
        self._say(f"> {text}", "bold")
        if isinstance(action, MissionAction) and action.command == "quit":
            await self._quit()
            return
        if isinstance(action, DetailAction):
            sysid = action.sysid if action.sysid is not None else self.selected
            if sysid is not None:
                self.push_screen(DetailScreen(sysid))
            return
        if isinstance(action, VehicleAction) and action.command == "kill":
            targets = action.targets
            assert isinstance(targets, tuple) and len(targets) == 1  # the parser's promise
            if not await self.push_screen_wait(
                ConfirmScreen(f"Kill vehicle {targets[0]}? Its motors stop now, in the air too.")
            ):
                self._say("kill: cancelled", "")
                return
        try:
            await self.gcs.call("run", action, self.selected)
        except GcsDown as e:
            self.message(str(e))
        except Exception as e:  # never a traceback for the operator
            self._say(f"{text}: failed: {type(e).__name__}: {e}", "red")
        finally:
            self.show_lines()

    async def _quit(self) -> None:
        land = False
        try:  # asked on the GCS's loop, where the backend lives
            airborne = await self.gcs.call("any_in_air")
        except GcsDown:
            airborne = False
        if airborne:
            choice = await self.push_screen_wait(QuitScreen())
            if choice == "cancel":
                self._say("quit: cancelled", "")
                return
            land = choice == "land"
        self._quitting = True
        try:
            self.report = await self.gcs.call("shutdown", land=land)
        except Exception as e:
            self._say(f"quit: {type(e).__name__}: {e}", "red")
        self.show_lines()
        self.exit(return_code=0)

    def _gcs_stopped(self, error: BaseException | None) -> None:
        """The GCS has ended (on the UI's loop). A crash is shown and the console quits;
        its backend is closed already (the GCS closes it before it ends)."""
        if not self.is_running or (error is None and self._quitting):
            return
        self.show_lines()
        why = "stopped" if error is None else f"crashed: {type(error).__name__}: {error}"
        self.message(f"the ground station {why}; the console quits")
        if self.is_running:
            self.exit(return_code=3, message=f"uav-hunt console: the ground station {why}")

    async def on_unmount(self) -> None:
        if not self._owns_gcs:  # its owner stops it
            self.gcs.on_stop = None
            return
        await self.gcs.aclose()  # closes the backend (no landing) if the operator did not


def run_console(scenario: Scenario, options: RunOptions) -> int:
    """Run the console until the operator quits; the exit code. However it ends (quit,
    Ctrl-C, a crash), the ground station is stopped and its processes with it."""
    app = ConsoleApp(scenario, options)
    try:
        app.run()
    finally:
        app.gcs.stop()
    return app.return_code or 0


__all__ = ["ConsoleApp", "ConsoleCommands", "ConfirmScreen", "DetailScreen", "QuitScreen",
           "run_console"]
