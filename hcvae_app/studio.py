"""The studio (``hcvae-studio``): a local page to try a text, a touch, a tool, a work
piece and an arm, and watch the station write it in Meshcat, with the plate, the force
plot and the summary's figures beside the view when the run ends.

What carries the page: Python's own `http.server` for the page and its three requests
(the choices, a run, the run's state), and Drake's Meshcat, embedded, for the 3D view
(its controls orbit it; its own buttons and sliders have no text field or choice list,
which the form needs). Nothing to install beyond the project. The page is served from a
thread; the runs go on the thread that made the Meshcat (Drake's Meshcat takes calls
from that thread only), one at a time; a second replaces the first's scene and files. A
choice the scenario refuses is one line on the page, and nothing runs or changes.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from dataclasses import dataclass, field
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

SURFACES = ("plate", "tilted:20", "cylinder:0.1")
FIGURES = (  # the summary's figures the page shows: (key, label, unit scale, unit)
    ("force_rmse_n", "force RMSE", 1.0, "N"),
    ("position_rmse_xy_m", "position RMSE", 1e3, "mm"),
    ("contact_fraction", "contact", 100.0, "%"),
    ("mark_completeness", "mark completeness", 100.0, "%"),
    ("mark_precision", "mark precision", 100.0, "%"),
    ("max_force_n", "max force", 1.0, "N"),
    ("real_time_factor", "real-time factor", 1.0, ""),
)
RESULT_FILES = ("plate.png", "forces.png")


def choices() -> dict:
    """What the page offers: touches, methods, tools, surfaces, arms."""
    from drake_systems.arm import ARM_NAMES
    from hcvae.registry import available_touches
    from hcvae.tool import TOOLS, TOUCH_METHODS

    return {
        "touch": available_touches(),
        "touch_method": list(TOUCH_METHODS),
        "tool": ["", *TOOLS],
        "surface": list(SURFACES),
        "arm": list(ARM_NAMES),
    }


def scenario_of_form(form: dict):
    """The `Scenario` of the page's form (its fields as strings and a boolean).

    Raises:
        ValueError: a field the scenario refuses, in one line naming it.
    """
    from drake_systems.scenario import Scenario
    from hcvae_common.typed import from_data

    form = dict(form)
    text = str(form.pop("text", "")).strip().upper()
    if not text:
        raise ValueError("text: type a letter or a text")
    data = {"char": text} if len(text) == 1 else {"text": text}
    for key in ("touch", "touch_method", "surface", "arm"):
        if form.get(key):
            data[key] = str(form[key])
    if form.get("tool"):
        data["tool"] = str(form["tool"])
    for key, kind in (("height_offset_mm", float), ("seed", int)):
        value = str(form.get(key, "")).strip()
        if value:
            try:
                data[key] = kind(value)
            except ValueError:
                raise ValueError(f"{key}: {value!r} is not a number") from None
    data["force_control"] = bool(form.get("force_control", True))
    return from_data(Scenario, data)


@dataclass
class RunState:
    """The studio's one run, as the page polls it."""

    state: str = "idle"  # idle, planning, running, done, failed
    message: str = ""
    label: str = ""
    simulated_s: float = 0.0
    duration_s: float = 0.0
    requested_at: float = 0.0
    first_frame_s: float | None = None  # from the request to the first live frame
    figures: dict = field(default_factory=dict)
    files: list = field(default_factory=list)
    runs: int = 0  # how many runs have ended: the page's images are fetched anew by it


class Studio:
    """The page's server. `serve` serves the page from a thread and runs what the page
    asks for on this one, until interrupted; `start` only serves, and `run_next` runs
    one request on the calling thread (the one that made the studio)."""

    def __init__(self, *, port: int = 8765, out_dir: Path = Path("runs/studio")):
        from pydrake.geometry import StartMeshcat

        self.meshcat = StartMeshcat()
        self.meshcat_url = self.meshcat.web_url()  # (the page's thread may not call Meshcat)
        self.out_dir = Path(out_dir)
        self.state = RunState()
        self._lock = threading.Lock()
        self._requests: queue.Queue = queue.Queue()
        studio = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # quiet: the terminal shows the runs
                pass

            def _send(self, code, body: bytes, kind: str):
                self.send_response(code)
                self.send_header("Content-Type", kind)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                self.wfile.write(body)

            def _json(self, code, data):
                self._send(code, json.dumps(data).encode(), "application/json")

            def do_GET(self):
                path = self.path.split("?")[0]
                if path == "/":
                    page = PAGE.replace("MESHCAT_URL", studio.meshcat_url)
                    self._send(HTTPStatus.OK, page.encode(), "text/html; charset=utf-8")
                elif path == "/choices":
                    self._json(HTTPStatus.OK, choices())
                elif path == "/status":
                    with studio._lock:
                        self._json(HTTPStatus.OK, studio.state.__dict__)
                elif path.startswith("/files/") and path[len("/files/") :] in RESULT_FILES:
                    file = studio.out_dir / path[len("/files/") :]
                    if file.is_file():
                        self._send(HTTPStatus.OK, file.read_bytes(), "image/png")
                    else:
                        self._send(HTTPStatus.NOT_FOUND, b"", "text/plain")
                else:
                    self._send(HTTPStatus.NOT_FOUND, b"not found", "text/plain")

            def do_POST(self):
                if self.path != "/run":
                    return self._send(HTTPStatus.NOT_FOUND, b"not found", "text/plain")
                length = int(self.headers.get("Content-Length", 0))
                try:
                    form = json.loads(self.rfile.read(length) or b"{}")
                    message = studio.submit(form)
                except (ValueError, TypeError) as e:
                    return self._json(HTTPStatus.BAD_REQUEST, {"error": str(e).splitlines()[0]})
                if message:
                    return self._json(HTTPStatus.CONFLICT, {"error": message})
                self._json(HTTPStatus.ACCEPTED, {"ok": True})

        self.server = ThreadingHTTPServer(("127.0.0.1", port), Handler)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.server_address[1]}/"

    def serve(self) -> None:
        self.start()
        while True:
            self.run_next()

    def run_next(self, timeout: float | None = None) -> bool:
        """Runs the next requested run on this thread; False if none came in `timeout`."""
        try:
            scenario = self._requests.get(timeout=timeout)
        except queue.Empty:
            return False
        self._run(scenario)
        return True

    def start(self) -> threading.Thread:
        self._serving = threading.Thread(target=self.server.serve_forever, daemon=True)
        self._serving.start()
        return self._serving

    def close(self) -> None:
        if getattr(self, "_serving", None) is not None:  # (shutdown waits for serving)
            self.server.shutdown()
        self.server.server_close()

    def submit(self, form: dict) -> str | None:
        """Starts a run of the form's scenario; returns why not (a run is going), or None.

        Raises:
            ValueError: the form's scenario is refused (nothing runs or changes).
        """
        scenario = scenario_of_form(form)  # refused here: nothing has changed
        with self._lock:
            if self.state.state in ("planning", "running"):
                return "a run is going: wait for it to end"
            runs = self.state.runs
            self.state = RunState(
                state="planning", label=scenario.label, requested_at=time.perf_counter(),
                runs=runs, figures=self.state.figures, files=self.state.files,
            )  # fmt: skip
        self._requests.put(scenario)
        return None

    def _set(self, *, ended: bool = False, **changes) -> None:
        """Changes the run's state (`ended`: one more run has ended)."""
        with self._lock:
            for k, v in changes.items():
                setattr(self.state, k, v)
            self.state.runs += int(ended)

    def _run(self, scenario) -> None:
        from drake_systems.plan import make_plan
        from hcvae_app.run import simulate

        try:
            plan = make_plan(scenario)
            self._set(state="running", duration_s=plan.command.end_time)

            def on_time(t: float) -> None:
                with self._lock:
                    self.state.simulated_s = t
                    if self.state.first_frame_s is None:
                        self.state.first_frame_s = time.perf_counter() - self.state.requested_at

            result = simulate(
                plan,
                out_dir=self.out_dir,
                progress=False,
                record_html=False,
                live=self.meshcat,
                on_time=on_time,
            )
        except Exception as e:  # a run's failure, or a refused plan, is one line on the page
            message = str(e).splitlines()[0] if str(e) else type(e).__name__
            self._set(state="failed", message=message, ended=True)
            return
        s = result.summary
        self._set(
            state="done",
            message=f"{scenario.label}: simulated {s['simulated_time_s']:.1f} s",
            figures={
                label: [None if s.get(key) is None else round(float(s[key]) * scale, 3), unit]
                for key, label, scale, unit in FIGURES
            },
            files=[f for f in RESULT_FILES if (self.out_dir / f).is_file()],
            ended=True,
        )


PAGE = """<!doctype html>
<html><head><meta charset="utf-8"><title>hcvae studio</title>
<style>
 body { margin: 0; font: 13px sans-serif; display: flex; height: 100vh; }
 #side { width: 330px; padding: 10px; overflow-y: auto; box-sizing: border-box; }
 #view { flex: 1; border: 0; }
 label { display: block; margin: 6px 0 2px; }
 input, select { width: 100%; box-sizing: border-box; }
 input[type=checkbox] { width: auto; }
 button { margin-top: 10px; width: 100%; padding: 6px; font-size: 14px; }
 #line { margin-top: 8px; min-height: 1.2em; }
 .error { color: #b00; }
 img { width: 100%; margin-top: 6px; }
 table { width: 100%; border-collapse: collapse; margin-top: 6px; }
 td { padding: 1px 4px; border-bottom: 1px solid #ddd; }
</style></head>
<body>
<div id="side">
 <b>hcvae studio</b>
 <label>text <input id="text" value="A"></label>
 <label>touch <select id="touch"></select></label>
 <label>touch method <select id="touch_method"></select></label>
 <label>tool (empty: the touch's) <select id="tool"></select></label>
 <label>surface <select id="surface"></select></label>
 <label>arm <select id="arm"></select></label>
 <label>height offset [mm] <input id="height_offset_mm" value="0"></label>
 <label>seed (empty: the mean) <input id="seed" value=""></label>
 <label><input type="checkbox" id="force_control" checked> force control</label>
 <button id="run">run</button>
 <div id="line"></div>
 <table id="figures"></table>
 <div id="images"></div>
</div>
<iframe id="view" src="MESHCAT_URL"></iframe>
<script>
const $ = (id) => document.getElementById(id);
const fields = ["text", "touch", "touch_method", "tool", "surface", "arm",
                "height_offset_mm", "seed"];
let shownRuns = -1;
fetch("/choices").then(r => r.json()).then(c => {
  for (const [key, values] of Object.entries(c)) {
    $(key).innerHTML = values.map(v => `<option value="${v}">${v || "(auto)"}</option>`).join("");
  }
});
function line(text, error) { $("line").textContent = text; $("line").className = error ? "error" : ""; }
$("run").onclick = async () => {
  const form = Object.fromEntries(fields.map(f => [f, $(f).value]));
  form.force_control = $("force_control").checked;
  line("starting ...");
  const r = await fetch("/run", {method: "POST", body: JSON.stringify(form)});
  if (!r.ok) { line((await r.json()).error, true); return; }
  line("planning ...");
};
async function poll() {
  const s = await (await fetch("/status")).json();
  if (s.state === "planning") line(`planning ${s.label} ...`);
  if (s.state === "running") line(`writing ${s.label}: ${s.simulated_s.toFixed(1)} of ${s.duration_s.toFixed(1)} s`);
  if (s.state === "failed" && s.runs !== shownRuns) { line(s.message, true); shownRuns = s.runs; }
  if (s.state === "done" && s.runs !== shownRuns) {
    shownRuns = s.runs;
    line(s.message);
    $("figures").innerHTML = Object.entries(s.figures).map(([k, [v, u]]) =>
      `<tr><td>${k}</td><td>${v === null ? "-" : v} ${u}</td></tr>`).join("");
    $("images").innerHTML = s.files.map(f => `<img alt="${f}" src="/files/${f}?run=${s.runs}">`).join("");
  }
  setTimeout(poll, 400);
}
poll();
</script>
</body></html>
"""
