"""Speed against error: the raw moderngl baselines, the standard scenes, the sweep and its report.

:mod:`.raw` (the hand-written moderngl baselines), :mod:`.scenes` (the standard scenes),
:mod:`.report` (error figures, Pareto front, advisor, writers) and :mod:`.run` (timing, the sweep
:func:`run_bench` and ``shadelab bench``'s :func:`main`).
"""

from .raw import RawScene
from .report import (
                     advise,
                     flip_available,
                     flip_error,
                     image_error,
                     markdown_table,
                     pareto_front,
                     write_json,
                     write_markdown,
)
from .run import interleave, machine_info, main, run_bench, summarize
from .scenes import SCENES, Scene

__all__ = [
    "main",
    "advise",
    "pareto_front",
    "summarize",
    "interleave",
    "machine_info",
    "RawScene",
    "Scene",
    "SCENES",
    "image_error",
    "flip_available",
    "flip_error",
    "write_json",
    "write_markdown",
    "markdown_table",
    "run_bench",
]
