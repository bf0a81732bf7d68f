"""The compiled backend (numba): :class:`NumbaEvaluator`, first and second
order. The package's layout and the evaluator's complications are in
``evaluator``'s docstring; docs/model.md says which files a new joint kind touches."""

from .evaluator import NumbaEvaluator
from .layout import BLOCK_MIN_BATCH, LANES, SINCOS_LIMIT
from .threads import SPLIT_CHUNK, SPLIT_MIN_BYTES

__all__ = ["NumbaEvaluator", "LANES", "BLOCK_MIN_BATCH", "SINCOS_LIMIT", "SPLIT_MIN_BYTES", "SPLIT_CHUNK"]
