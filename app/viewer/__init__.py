"""The viser viewer of ``dhscope serve``: inspect, teach and diagnose a DH identification.

Modules, one job each:
  app          the server and one ClientSession per browser tab
  state        what a tab asked for (inputs, conventions, view, one-shot requests)
  sources      inputs to a loaded source; the ``serve SOURCE`` argument
  controller   the one place that recomputes and redraws (inside client.atomic())
  panels       the GUI: callbacks record requests, ``show_*`` methods display results
  tables       markdown of fit quality, pair relations and change summaries
  layers       scene layers of an identification (points, fits, axes, frames, chains)
  stepper      the step-by-step construction of the frames
  urdf_model   the robot's URDF model
  uploads      the upload cap, enforced while an upload's parts arrive
"""

from dhscope.app.viewer.app import ClientSession, ServeConfig, ViewerApp

__all__ = ["ClientSession", "ServeConfig", "ViewerApp"]
