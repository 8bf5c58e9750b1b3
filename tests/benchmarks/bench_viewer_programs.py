"""The shader programs a page compiles for the demo's first screen, and what each costs.

Run from the repository root (needs /usr/bin/chromium and playwright)::

    python tests/benchmarks/bench_viewer_programs.py            # 2 fresh pages
    python tests/benchmarks/bench_viewer_programs.py --pages 4

It serves the demo as ``bench_viewer_browser.py`` does and wraps WebGL's calls in each
page before the page's own scripts run: every program is labelled with its three.js
material type and the defines that make it a program of its own, and its first draw is
timed between two 1-pixel reads (``readPixels`` waits for the GPU process, where the
program is compiled and linked on first use: in software WebGL that is the cost). It
prints, per page, the first table's time, then each program in the order first drawn,
with its milliseconds and the page clock at that moment. The reads slow the page a
little: the figures say which programs there are and which cost most, not the first
table's time (``bench_viewer_browser.py`` measures that). Nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests" / "benchmarks"))

from bench_viewer_browser import open_to_first_table, served_demo  # noqa: E402

DEFINES = (
    "USE_INSTANCING",
    "USE_INSTANCING_COLOR",
    "USE_COLOR",
    "OPAQUE",
    "WORLD_UNITS",
    "VISER_LINE_FRINGE",
    "DOUBLE_SIDED",
    "USE_SHADOWMAP",
    "FLAT_SHADED",
)
"""The defines that split one material into several programs, shown with each."""

WRAP = r"""(defines) => {
  window.__programs = [];
  const label = new WeakMap(), fresh = new WeakSet();
  let current = null;
  for (const C of [WebGLRenderingContext, WebGL2RenderingContext]) {
    const P = C.prototype;
    const source = P.shaderSource;
    P.shaderSource = function (shader, src) {
      const type = src.match(/#define SHADER_TYPE (\S+)/);
      const name = src.match(/#define SHADER_NAME (\S+)/);
      const fragment = src.includes("gl_FragColor") || src.includes("pc_fragColor");
      if (fragment || src.includes("out highp vec4")) {
        const on = defines.filter((d) => src.includes("#define " + d + "\n"));
        const what = (type ? type[1] : "?") + (name ? ":" + name[1] : "");
        label.set(shader, what + (on.length ? " [" + on.join(", ") + "]" : ""));
      }
      return source.call(this, shader, src);
    };
    const attach = P.attachShader;
    P.attachShader = function (program, shader) {
      if (label.has(shader)) label.set(program, label.get(shader));
      fresh.add(program);
      return attach.call(this, program, shader);
    };
    const use = P.useProgram;
    P.useProgram = function (program) { current = program; return use.call(this, program); };
    const draws = ["drawElements", "drawArrays", "drawElementsInstanced", "drawArraysInstanced"];
    for (const d of draws) {
      const draw = P[d];
      if (!draw) continue;
      P[d] = function (...args) {
        if (current && fresh.has(current)) {
          fresh.delete(current);
          const px = new Uint8Array(4);
          this.readPixels(0, 0, 1, 1, this.RGBA, this.UNSIGNED_BYTE, px);
          const t = performance.now();
          const out = draw.apply(this, args);
          this.readPixels(0, 0, 1, 1, this.RGBA, this.UNSIGNED_BYTE, px);
          window.__programs.push([t, performance.now() - t, label.get(current) || "?"]);
          return out;
        }
        return draw.apply(this, args);
      };
    }
  }
}"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pages", type=int, default=2)
    args = parser.parse_args()
    print(f"load average at the start: {_load()}")
    with served_demo() as (app, browser):
        for _ in range(args.pages):
            _one_page(browser, app.url)
    print(f"load average at the end: {_load()}")
    return 0


def _one_page(browser, url: str) -> None:
    page, opened, shown = open_to_first_table(browser, url, f"({WRAP})({list(DEFINES)!r})")
    time.sleep(3.0)  # the programs drawn after the table too
    programs = page.evaluate("window.__programs")
    page.close()
    table = "no table within 60 s" if shown is None else f"first table {shown - opened:.0f} ms"
    print(
        f"page: {len(programs)} programs, {sum(p[1] for p in programs):.0f} ms on their "
        f"first draws; connected at {opened or 0:.0f} ms, {table}"
    )
    for at, ms, what in programs:
        print(f"  {at:7.0f} ms  {ms:5.0f} ms  {what}")


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


if __name__ == "__main__":
    sys.exit(main())
