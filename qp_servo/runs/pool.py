"""TODO."""

from __future__ import annotations


def balanced_workers(tasks: int, cores: int) -> int:
    r"""Worker processes that finish ``tasks`` runs of equal length soonest on ``cores``.

    With :math:`w` workers the runs go in waves of :math:`w`; a wave of :math:`k`
    runs takes :math:`\max(1, k / C)` run-times on :math:`C` cores (more runs than
    cores share them). The makespan
    :math:`(\lceil n/w \rceil - 1)\max(1, w/C) + \max(1, k_{last}/C)` is minimised
    over :math:`C \le w \le n` (the fewest workers on a tie). Five runs on two cores:
    three workers (waves of 3 and 2: 2.5 run-times), not two (2, 2, 1: 3 run-times).
    """
    tasks, cores = max(1, int(tasks)), max(1, int(cores))
    if tasks <= cores:
        return tasks

    def makespan(w: int) -> float:
        waves = -(-tasks // w)
        last = tasks - w * (waves - 1)
        return (waves - 1) * max(1.0, w / cores) + max(1.0, last / cores)

    return min(range(cores, tasks + 1), key=lambda w: (makespan(w), w))


def worker_count(tasks: int, cores: int, workers: int | None = None) -> int:
    """The worker processes of ``tasks`` runs on ``cores``: ``workers`` if given (at
    most one per run), else :func:`balanced_workers`.

    Raises:
        ValueError: If ``workers`` is given and below 1.
    """
    if workers is None:
        return balanced_workers(tasks, cores)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    return min(max(1, int(tasks)), int(workers))
