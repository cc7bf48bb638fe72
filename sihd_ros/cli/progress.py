"""A progress bar on a terminal, silence elsewhere (logs, CI, pipes)."""

from __future__ import annotations

from contextlib import contextmanager
import sys
from typing import Callable, Iterator, Optional

from tqdm import tqdm


@contextmanager
def progress_bar(description: str, total: Optional[int] = None, unit: str = 'it',
                 enabled: bool = True) -> Iterator[Callable[[int], None]]:
    """Yield an ``advance(n)`` callback drawing a bar on stderr when it is a TTY.

    ``enabled=False`` draws none (a worker among others, whose bars would mix).
    """
    bar = tqdm(total=total, desc=description, unit=unit, unit_scale=True, leave=False,
               disable=not (enabled and sys.stderr.isatty()), file=sys.stderr)

    def advance(n: int) -> None:
        bar.update(n)

    try:
        yield advance
    finally:
        bar.close()
