"""TODO."""

from __future__ import annotations

import json

from .args import _open_sink, _scenario, _scene_spec, _specs, _writable_file


def _cmd_run(args) -> int:
    from ..outputs.progress import Progress
    from ..runs.compare import print_table
    from ..runs.episode import run_controller

    scenario = _scenario(args)
    (spec,) = _specs([args.controller], args, scenario)
    metrics_path = _writable_file(args.metrics_json) if args.metrics_json else None
    stream = _open_sink(args, "qp_servo")
    bar = Progress(1, "steps", enabled=not args.quiet)
    scene = _scene_spec(args)
    if stream is None:
        result = run_controller(spec, scenario, progress=bar, scene=scene)
    else:
        from ..recording import close_stream
        from ..runs.episode import recorder_factory

        try:
            observers = recorder_factory(stream, spec.name, "", args.image_every)
            result = run_controller(
                spec, scenario, observers, progress=bar, keep_images=True, scene=scene
            )
        finally:
            close_stream(stream)
    bar.close()
    print_table([result.metrics], args.format)
    if args.rrd:
        print(f"recording written to {args.rrd} (open it with: rerun {args.rrd})")
    if metrics_path is not None:
        metrics_path.write_text(json.dumps(result.metrics, indent=2) + "\n")
        print(f"metrics written to {metrics_path}")
    return 0
