"""Offscreen rendering of the eye camera: :mod:`.renderer` (:class:`EyeRenderer`,
headless EGL by default) and :mod:`.culling` (the geoms outside the view, skipped)."""
