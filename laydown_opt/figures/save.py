"""Every plan figure, rendered first and written all together or not at all."""


from __future__ import annotations

import io
import logging
import os
from pathlib import Path

from matplotlib.figure import Figure

from crane_core.io import atomic_write_bytes, write_transaction
from laydown_opt.figures.animation import _keyframe_png, _render_gif_temp, render_keyframe
from laydown_opt.figures.plan import (
    plot_angles,
    plot_envelope_trajectory,
    plot_forces_margins,
    plot_motor_commands,
    plot_motor_rpm,
    plot_surface_trajectory,
)
from laydown_opt.figures.series import ANIMATION_FPS, ANIMATION_SECONDS, DPI, FIGURE_FILES, _sources
from laydown_opt.model import envelope as env

log = logging.getLogger(__name__)


# =====================================================================================
# 7. Everything, transactionally
# =====================================================================================
def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def save_plan_figures(plan, out_dir, profile=None, verification=None, animate: bool = True
                      ) -> dict[str, Path]:
    """Render every plan figure, then write them all; a failure leaves none of them.

    Parameters
    ----------
    plan : Plan.  A plan with a trajectory (or a MotorProfile, when only that is at hand).
    out_dir : directory, created if missing.
    profile : MotorProfile, optional.  Overlaid on the time plots and the maps, and animated
        instead of the plan; its task supplies the drawn limits.
    verification : Verification, optional (default ``profile.verification``).  Worst margins
        and unsafe-stop stretches on the forces figure.
    animate : bool.  Also render the GIF (the slowest part, a few seconds).

    Returns
    -------
    dict key -> Path of the file written, keys and names as in :data:`FIGURE_FILES`
    (``motors, angles, forces, envelope, surface, keyframe``; ``rpm`` when a profile is given
    and the task's ``[drives]`` gives a wheel or drum diameter; with ``animate``,
    ``animation``).

    Every file is rendered into a staging directory and then moved into ``out_dir`` by
    :func:`crane_core.io.write_transaction`: if rendering or a write fails nothing of this
    call remains (an earlier run's files are restored), and the error propagates.
    """
    out = Path(out_dir)
    if verification is None and profile is not None:
        verification = getattr(profile, "verification", None)
    _, task = _sources(plan, profile)
    table = env.envelope_table(task, step_deg=0.5)
    renderers = {
        "motors": lambda: plot_motor_commands(plan, profile),
        "angles": lambda: plot_angles(plan, profile),
        "forces": lambda: plot_forces_margins(plan, profile, verification),
        "envelope": lambda: plot_envelope_trajectory(plan, profile, table),
        "surface": lambda: plot_surface_trajectory(plan, profile, table),
    }
    if profile is not None and hasattr(profile, "motor_rpm") and profile.motor_rpm():
        renderers["rpm"] = lambda: plot_motor_rpm(profile)
    keys = list(renderers) + ["keyframe"] + (["animation"] if animate else [])

    def render(staging: Path) -> None:
        for name, make in renderers.items():
            atomic_write_bytes(staging / FIGURE_FILES[name], _png(make()))
        atomic_write_bytes(staging / FIGURE_FILES["keyframe"],
                           _keyframe_png(render_keyframe(plan, profile)))
        if animate:
            gif = _render_gif_temp(plan, profile, staging / FIGURE_FILES["animation"],
                                   ANIMATION_FPS, ANIMATION_SECONDS)  # real time or k x
            os.replace(gif, staging / FIGURE_FILES["animation"])

    write_transaction(out, render)  # all figures or none (crane_core.io)
    written = {k: out / FIGURE_FILES[k] for k in keys}
    log.info("wrote %d plan figures to %s", len(written), out)
    return written
