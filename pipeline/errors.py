"""Errors that stop one input with a readable message.

Every problem a user can cause (a missing file, a truncated recording, a typo
in the manifest) is raised as :class:`InputError`. The command line prints it
as one line and exits with status 2; a Snakemake rule lets it fail that job
alone.
"""

from __future__ import annotations

from os import PathLike


class InputError(Exception):
    """A problem with one input file, named in the message.

    Parameters
    ----------
    path : path-like | None
        The file (or folder) the problem is in.
    problem : str
        What is wrong, in words a user can act on.
    """

    exit_status = 2

    def __init__(self, path: str | PathLike | None, problem: str) -> None:
        self.path = None if path is None else str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}" if self.path else problem)

    def __reduce__(self):
        # Pickled by its two arguments (not its message), so it crosses from a worker process intact.
        return type(self), (self.path, self.problem)
