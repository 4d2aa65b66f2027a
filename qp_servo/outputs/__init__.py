"""What a run or a comparison writes for people: :mod:`.table` (the printed metrics),
:mod:`.figure` (``comparison.png``), :mod:`.palette` (one colour per controller, in
every output), :mod:`.overlay` (the demo's image), :mod:`.progress` (progress lines)."""
