"""The argument parser of every ``shadelab`` command line (``shadelab``, ``shadelab bench``)."""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

__all__ = ["Parser"]


class Parser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose usage errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> NoReturn:  # one line, exit 2
        """Print ``shadelab: error: MESSAGE`` on stderr and exit with status 2.

        Parameters
        ----------
        message : str
            What is wrong with the command line.

        Raises
        ------
        SystemExit
            Always, with status 2.
        """
        print(f"shadelab: error: {message}", file=sys.stderr)
        raise SystemExit(2)
