"""The simulated closed loop: :mod:`.closed_loop` (:class:`ClosedLoop`: physics, render,
detect, faults, law, command), :mod:`.step_record` (what each step reports to its
observers), :mod:`.faults` (the camera's noise, drops and latency)."""
