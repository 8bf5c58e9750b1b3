"""The viser viewer of ``dhscope serve``: inspect, teach and diagnose a DH identification.

Modules, one job each:
  app          the server and one ClientSession per browser tab
  state        what a tab asked for (inputs, conventions, view, one-shot requests)
  sources      inputs to a loaded source; the ``serve SOURCE`` argument
  controller   the one place that recomputes and redraws (inside client.atomic())
  compute      one complete identification of a tab, with its caches
  staging      recording uploads: checked, staged, identified together
  session_io   saved sessions and exports
  step_playback  the Step tab's Play thread
  panels       the GUI: a status line and one class per tab (``tabs/``)
  tabs         source, conventions, tables, diagnostics, step, layers, session
  typed        values typed and shown (deg, mm) to SI and back
  tables       markdown of fit quality, pair relations and change summaries
  layers       scene layers of an identification (points, fits, axes, frames, chains)
  step_model, step_text, step_schedule, step_scene
               the step-by-step construction: what a step is, its text, Play's
               timing, its drawing (modified_step_*: Craig's construction)
  urdf_model   the robot's URDF model
  uploads      the upload cap, enforced while an upload's parts arrive
"""

from dhscope.app.viewer.app import ClientSession, ServeConfig, ViewerApp

__all__ = ["ClientSession", "ServeConfig", "ViewerApp"]
