"""The one place geosim imports pyvista/VTK for pictures: off-screen, quiet."""

from __future__ import annotations


def offscreen_plotter(window_size=(1400, 1000), **kwargs):
    """An off-screen pyvista Plotter on a white background, with VTK's console log silenced.

    ``kwargs`` go to :class:`pyvista.Plotter` (e.g. ``shape=(1, 2)`` for two views).

    Without a display VTK logs a warning about the X server on every render; geosim renders
    off-screen on purpose, so the warning says nothing to the user.

    One sample per pixel instead of pyvista's default eight: off-screen rendering is in
    software here, and the eightfold multisampling took 2.5-3 times as long per 3-D view
    (9.95-11.2 s against 3.5-5.2 s for three stage views of the default scene, in the same
    process) for edges that look the same at the pictures' 2200 x 1100 pixels.
    """
    import copy

    import pyvista as pv
    from vtkmodules.vtkCommonCore import vtkLogger

    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    pv.OFF_SCREEN = True
    theme = copy.deepcopy(pv.global_theme)  # the user's global theme stays as it is
    theme.multi_samples = 1
    plotter = pv.Plotter(off_screen=True, window_size=window_size, theme=theme, **kwargs)
    plotter.set_background("white", all_renderers=True)
    return plotter
