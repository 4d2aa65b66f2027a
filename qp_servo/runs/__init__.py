"""Running episodes: :mod:`.episode` (one run: :func:`run_episode`,
:func:`run_controller`, :class:`ControllerSpec`, :class:`SceneSpec`), :mod:`.compare`
(several controllers side by side), :mod:`.pool` (the one process pool used by compare,
sweeps and benchmarks)."""
