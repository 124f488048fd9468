"""Error types. `InputError` is bad user input: the CLI prints it on one line and exits with 2."""

from __future__ import annotations

from pathlib import Path


class InputError(Exception):
    """Bad input from the user: names the file (if any) and what is wrong with it."""

    def __init__(self, source: str | Path | None, problem: str) -> None:
        self.source = None if source is None else str(source)
        self.problem = problem
        super().__init__(self.one_line())

    def __reduce__(self):  # type: ignore[no-untyped-def]
        """Picklable, so an InputError raised in a worker process reaches the parent as itself."""
        return (InputError, (self.source, self.problem))

    def one_line(self) -> str:
        text = self.problem if self.source is None else f"{self.source}: {self.problem}"
        return " ".join(text.split())
