"""Open the lab from Python (a script, a notebook) on your own controller, with no file needed.

:func:`run` is ``twolink lab --controller ...`` for a Python object: a function
``torque(t, q, qd, goal, arm)``, a :class:`twolink.Controller` subclass or
instance, or a file name. It blocks until the window closes; with
``headless=True`` it plays a script off-screen on the simulated clock and
returns the report. pygame-ce is imported only when this runs.

Example
-------
>>> import twolink.lab
>>> def torque(t, q, qd, goal, arm):
...     return 300.0 * (arm.ik_near(goal.target, q) - q) - 30.0 * qd + arm.gravity(q)
>>> rep = twolink.lab.run(torque, scene="follow", headless=True, until=0.2,
...                       script={"events": [{"t": 0.0, "move": [0.6, 1.0]}]})
>>> rep["controller"]
'yours'
"""

from __future__ import annotations

import os

__all__ = ["run"]


def run(controller=None, scene: str | None = None, compare: bool = False, params=None, headless: bool = False,
        script=None, until: float | None = None, size=None, screenshot=None, **settings):
    """Open the lab on ``controller`` (blocking), or run it headless and return the report.

    Parameters
    ----------
    controller : callable, Controller, str or Path, optional
        Your controller: ``torque(t, q, qd, goal, arm)`` (its ``PARAMS`` attribute, if any,
        gives the live rows), a :class:`twolink.Controller` subclass or instance, or
        ``"FILE.py[:NAME]"`` (reloaded when saved). None opens the lab with twolink's own.
    scene : {"follow", "wall", "spring", "workspace"}, optional
        The starting scene (default: the script's, or follow).
    compare : bool
        Show the ghost of twolink's own controller beside yours.
    params : dict, optional
        Values for your ``PARAMS``.
    headless : bool
        No window: play ``script`` on the simulated clock and return the report.
    script : str, Path, dict or Script, optional
        A TOML script file (docs/lab.md), or its contents as a dict.
    until : float, optional
        Headless: stop at this script time (s); default 1 s after the last event.
    size : (int, int), optional
        Window size (px).
    screenshot : str or Path, optional
        Save the final frame as PNG.
    **settings
        Live parameters in display units, as a script's ``set`` (``tf=0.5``, ``k=800``...).

    Returns
    -------
    dict
        The lab's final report (SI units, radians): the scene's state and, with your
        controller, ``controller``, ``user_params``, ``user_error``, the ghost's state.

    Raises
    ------
    ValueError
        Bad settings, script or controller (a file that does not load, an unknown parameter).
    """
    from .app import require_pygame

    require_pygame()
    if headless:
        os.environ["SDL_VIDEODRIVER"] = "dummy"
        os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    from .app.app import DEFAULT_SIZE, Lab
    from .app.loop import check_until
    from .app.script import Script, load_script, parse_script
    from .app.settings import Settings

    lab_settings = Settings()
    for name, value in settings.items():
        lab_settings.set(name, value)
    lab = Lab(lab_settings, size=size or DEFAULT_SIZE, headless=headless, controller=controller, params=params,
              compare=compare)
    try:
        names = () if lab.user is None else tuple(lab.user.specs)
        if script is not None and not isinstance(script, Script):
            script = parse_script(script, user_names=names) if isinstance(script, dict) else \
                load_script(script, user_names=names)
        if script is not None and script.controller is not None and controller is None:
            lab.load_controller(script.controller, params)
        lab.switch(scene or (script.scene if script is not None else "follow"))
        if headless and until is None:
            until = (script.events[-1].t if script is not None and script.events else 0.0) + 1.0
        if until is not None:
            check_until(until, name="until")
        report = lab.run(until=until, script=script)
        if screenshot is not None:
            lab.screenshot(screenshot)
        return report
    finally:
        lab.close()
