"""Refinement and its uncertainty: the whole chain fitted to every sample, each
parameter's standard deviation, and the predicted error of the tracked point.

Run: ``python examples/02_refine_and_read_the_uncertainty.py``
"""

from __future__ import annotations

import math

from dhscope import identify_recording, load_robot, simulate


def main() -> None:
    recording = simulate(load_robot("ur3"), noise=5e-5, seed=2)
    ident = identify_recording(recording, robot="ur3")
    ref = ident.refinement
    if ref is None:
        print("no refinement ran:", "; ".join(ident.notes))
        return
    unc = ref.uncertainty
    print(
        f"residual RMS per coordinate: {ref.initial_residual_rms * 1e3:.4f} mm (geometric)"
        f" -> {ref.residual_rms * 1e3:.4f} mm (refined), noise estimate {unc.noise * 1e3:.4f} mm"
    )
    for name in unc.free_names:
        std = unc.std_of(name)
        # lengths in mm, angles in degrees: names starting with alpha/theta/beta are angles
        angle = name.startswith(("alpha", "theta", "beta"))
        shown = math.degrees(std) if angle else std * 1e3
        print(f"  {name:10s} std {shown:.4f} {'deg' if angle else 'mm'}")
    print(
        f"predicted FK error of the tracked point: RMS {unc.fk_rms * 1e3:.4f} mm,"
        f" 95 % {unc.fk_p95 * 1e3:.4f} mm"
    )


if __name__ == "__main__":
    main()
