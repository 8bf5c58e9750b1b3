"""Driving the viewer in headless Chromium: the settings and page helpers the browser
tests share (the fixtures are in this folder's conftest.py).

Edits go through the DOM as a user's would (clicks, option menus, file inputs);
results are read back from the DOM and from the tab's Python state. Label rectangles
are measured in the page itself (:func:`measure`): the projection and the text size are
the browser's, the label positions the scene tree's as sent to the page.
"""

from __future__ import annotations

import importlib.util
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import viser
import viser.transforms as vtf
from viewer_clients import wait_for

from dhscope.app.viewer.app import ClientSession, ServeConfig, ViewerApp

if TYPE_CHECKING:  # playwright is imported where a browser runs (conftest's fixture)
    from playwright.sync_api import Browser, Locator, Page

REPO = Path(__file__).resolve().parents[2]
ARTIFACTS = REPO / "test-artifacts"
"""Screenshots; look at them: they are the check that the page shows what the numbers say."""

CHROMIUM = Path("/usr/bin/chromium")
"""Debian's chromium (.ci/run installs it; never ``playwright install``: no internet)."""

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]

VIEWPORT = {"width": 1400, "height": 900}
"""The size the teaching issue was reported at: a quarter of the canvas is under the panel."""

PAGE_TIMEOUT_MS = 60_000
"""Per Playwright action: software WebGL and the UR3's meshes make the first paint take seconds."""


def missing_reason() -> str | None:
    """Why browser tests cannot run here, or None."""
    if not CHROMIUM.exists():
        return f"{CHROMIUM} not found (apt-get install chromium; .ci/run does it)"
    if importlib.util.find_spec("playwright") is None:
        return "the playwright package is not installed (pip install playwright)"
    return None


def serve(tmp_path: Path, source: str | None = None, **config: object) -> ViewerApp:
    """A started viewer on a free port, its sessions in ``tmp_path`` (the caller stops it)."""
    viewer = ViewerApp(
        ServeConfig(source=source, port=0, sessions_dir=tmp_path / "sessions", **config)  # type: ignore[arg-type]
    )
    viewer.start()
    return viewer


def identified(session: ClientSession) -> bool:
    """The tab's first identification and its diagnoses are drawn."""
    computed = session.controller.computed
    return computed is not None and computed.diagnoses is not None


def open_page(
    browser: Browser,
    app: ViewerApp,
    *,
    viewport: dict[str, int] = VIEWPORT,
    requests: list[str] | None = None,
    ready: Callable[[ClientSession], bool] = identified,
) -> tuple[Page, ClientSession]:
    """A new tab on the viewer, once connected and ``ready``; the WebGL notice closed.

    Args:
        viewport: The page's size (px).
        requests: If given, every URL the page requests is appended to it.
        ready: When the tab's session counts as built.
    """
    before = set(app.sessions)
    page = browser.new_page(viewport=viewport)
    if requests is not None:
        page.on("request", lambda request: requests.append(request.url))
    page.set_default_timeout(PAGE_TIMEOUT_MS)
    page.goto(f"{app.url}/?fixedDpr=1")
    page.wait_for_selector("canvas")
    assert wait_for(lambda: "Connecting..." not in page.inner_text("body"), timeout=60)

    def built() -> ClientSession | None:
        new = set(app.sessions) - before
        if not new:
            return None
        session = app.sessions[new.pop()]
        return session if ready(session) else None

    assert wait_for(built, timeout=60), "the tab's session was not built"
    session = built()
    assert session is not None
    notice = page.get_by_text("Software WebGL rendering detected")
    if notice.count():
        page.locator(".mantine-Notification-root").filter(has=notice).locator("button").click()
    assert wait_for(lambda: session.client.camera.image_width > 0, timeout=20)
    return page, session


def shot(page: Page, name: str) -> None:
    """Save ``test-artifacts/NAME.png`` once the last frame has rendered."""
    ARTIFACTS.mkdir(exist_ok=True)
    time.sleep(0.5)
    page.screenshot(path=str(ARTIFACTS / f"{name}.png"))


def open_tab(page: Page, label: str) -> None:
    """Click the panel's tab ``label``."""
    page.get_by_role("tab", name=label).click()


def dh_rows(page: Page) -> list[list[str]]:
    """The DH table as rendered (the Tables tab's first table on screen): cells per row.

    Hidden tabs' tables are in the DOM too (a take's sweeps on Load come first), hence
    the first *visible* one. Read in one script call: every Playwright call waits for the
    page's main thread, which software WebGL keeps busy, so cell-by-cell reads take
    seconds each.
    """
    open_tab(page, "Tables")
    page.locator("table:visible").first.wait_for()
    return page.evaluate(
        """() => {
            const table = Array.from(document.querySelectorAll("table"))
                .find(t => t.offsetParent !== null);
            return Array.from(table.querySelectorAll("tbody tr"))
                .map(tr => Array.from(tr.querySelectorAll("td")).map(td => td.innerText.trim()));
        }"""
    )


def slider_ranges(sliders: Locator) -> list[tuple[float, float]]:
    """Each slider's (aria-valuemin, aria-valuemax), as the page shows them (NaN if absent)."""
    return [
        (float(sliders.nth(i).get_attribute("aria-valuemin") or "nan"),
         float(sliders.nth(i).get_attribute("aria-valuemax") or "nan"))
        for i in range(sliders.count())
    ]  # fmt: skip


def choose(page: Page, handle: viser.GuiDropdownHandle, option: str) -> None:
    """Pick ``option`` in a dropdown through its menu; wait for the server to have it."""
    page.locator(f"[id='{handle._impl.uuid}']").click()
    page.get_by_role("option", name=option, exact=True).click()
    assert wait_for(lambda: handle.value == option), f"{option} did not reach the server"


def upload(page: Page, handle: viser.GuiUploadButtonHandle, name: str, content: bytes) -> None:
    """Give the upload button ``handle`` one file, as the file dialog would."""
    page.set_input_files(
        f"[id='file_upload_{handle._impl.uuid}']",
        files=[{"name": name, "mimeType": "text/csv", "buffer": content}],
    )


CAMERA_JS = """() => {
  const m = window.__viserMutable;
  const back = m.nodeRefFromName[""].matrixWorld.clone().invert();  // three's world -> viser's
  const eye = m.camera.position.clone();
  m.camera.getWorldPosition(eye);
  const ahead = eye.clone();
  m.camera.getWorldDirection(ahead);
  return [...eye.applyMatrix4(back).toArray(), ...ahead.transformDirection(back).toArray()];
}"""
"""The page's camera in viser's world: eye (m) and unit direction of view."""

LAYOUT_CAMERA_SLACK = 1e-4
"""A label layout is for the page's camera when the eyes agree to this fraction of the
distance looked at and the directions of view to this angle (rad): 0.1 px at 1000 px."""


def settle(page: Page, session: ClientSession | None = None, timeout: float = 15.0) -> bool:
    """Wait until the camera has stopped moving (our eased move, then the client's
    own smoothing): two reads 0.25 s apart agree. With ``session``, also until the
    labels on screen are laid out for that camera (the server lays them out for the
    view a move ends on, or for the camera the page reported): a step's move may not
    have started when the step is recorded, and a layout for another camera can set
    two labels over each other on this one. Returns whether that happened in time."""
    read = "() => window.__viserMutable.camera.matrixWorld.elements.slice()"
    last = page.evaluate(read)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        time.sleep(0.25)
        now = page.evaluate(read)
        if np.allclose(now, last, atol=1e-7) and (session is None or _laid_out_here(page, session)):
            return True
        last = now
    return False


def _laid_out_here(page: Page, session: ClientSession) -> bool:
    view = session.controller.director.label_view
    if view is None:
        return False
    camera = np.asarray(page.evaluate(CAMERA_JS))
    eye, ahead = camera[:3], camera[3:]
    reach = float(np.linalg.norm(view.look_at - view.position))
    want = (view.look_at - view.position) / reach
    return bool(
        np.linalg.norm(eye - view.position) <= LAYOUT_CAMERA_SLACK * reach
        and np.linalg.norm(ahead - want) <= LAYOUT_CAMERA_SLACK
    )


def panel_left(page: Page) -> float:
    """x (px) where the GUI panel starts: the left edge of its tab list."""
    box = page.get_by_role("tablist").first.bounding_box()
    assert box is not None
    return float(box["x"])


# --------------------------------------------------------------------------- labels


RECT_JS = """
([labels, points]) => {
  const m = window.__viserMutable;
  const cam = m.camera;
  const canvas = m.canvas.getBoundingClientRect();
  const ctx = document.createElement("canvas").getContext("2d");
  ctx.font = '12px -apple-system, BlinkMacSystemFont, "Segoe UI", "Roboto", ' +
    '"Helvetica Neue", Arial, sans-serif';
  const probe = ctx.measureText("Mg");
  const lineH = probe.fontBoundingBoxAscent + probe.fontBoundingBoxDescent;
  const pad = 0.2 * lineH;
  cam.updateMatrixWorld();
  const toPx = (v) => {
    const p = v.clone().project(cam);
    return [canvas.left + (p.x + 1) / 2 * canvas.width,
            canvas.top + (1 - p.y) / 2 * canvas.height, p.z];
  };
  const ref = m.nodeRefFromName["/dhscope/dh"];
  ref.updateMatrixWorld();
  const out = [];
  for (const [name, text, anchor, world] of labels) {
    const v = cam.position.clone();
    v.set(world[0], world[1], world[2]);
    v.applyMatrix4(ref.matrixWorld);  // viser's world (z up) -> three's
    const [x, y, z] = toPx(v);
    if (z > 1) continue;  // behind the camera
    const lines = text.split("\\n");
    const w = Math.max(...lines.map((l) => ctx.measureText(l).width)) + pad;
    const h = lineH * lines.length + pad;
    const [ay, ax] = anchor.split("-");
    const x0 = ax === "left" ? x : ax === "right" ? x - w : x - w / 2;
    const y0 = ay === "top" ? y : ay === "bottom" ? y - h : y - h / 2;
    out.push({name, text, rect: [x0, y0, x0 + w, y0 + h]});
  }
  // Scene points are in viser's world (z up): through the root's transform into three's.
  const pts = points.map((p) => {
    const v = cam.position.clone();
    v.set(p[0], p[1], p[2]);
    v.applyMatrix4(ref.matrixWorld);
    return toPx(v);
  });
  return {labels: out, points: pts, canvas: [canvas.left, canvas.top, canvas.right,
          canvas.bottom]};
}
"""
"""Label rectangles and projected points in canvas px, measured in the page."""


def _pose(handle: viser.SceneNodeHandle) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = vtf.SO3(np.asarray(handle.wxyz)).as_matrix()
    out[:3, 3] = handle.position
    return out


def label_nodes(session: ClientSession) -> list[tuple[str, str, str, list[float]]]:
    """(name, text, anchor, world position) of every label the tab shows.

    The world position and visibility come from the scene tree as sent to the page
    (each node's pose and visibility along its parents), the projection and the text
    size from the page itself.
    """
    registry = dict(session.client.scene._handle_from_node_name)
    out = []
    for name, handle in registry.items():
        if not isinstance(handle, viser.LabelHandle):
            continue
        parts = name.strip("/").split("/")
        pose, shown = np.eye(4), True
        for k in range(1, len(parts) + 1):
            node = registry.get("/" + "/".join(parts[:k]))
            if node is None:
                continue
            shown = shown and bool(node.visible)
            pose = pose @ _pose(node)
        if shown:
            out.append((name, handle.text, handle.anchor, pose[:3, 3].tolist()))
    return out


def measure(page: Page, session: ClientSession, points: np.ndarray) -> dict:
    """Label rectangles and projected ``points`` (canvas px), once every label is mounted."""
    labels = label_nodes(session)
    return page.evaluate(RECT_JS, [labels, np.asarray(points).tolist()])


def overlaps(labels: list[dict]) -> list[tuple[str, str]]:
    """The pairs of label texts whose rectangles intersect."""
    bad = []
    for i, a in enumerate(labels):
        for b in labels[i + 1 :]:
            ra, rb = a["rect"], b["rect"]
            if min(ra[2], rb[2]) > max(ra[0], rb[0]) and min(ra[3], rb[3]) > max(ra[1], rb[1]):
                bad.append((a["text"], b["text"]))
    return bad
