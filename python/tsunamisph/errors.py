"""User-facing errors: one clear message naming the file, the field and the fix.

Every check of user input raises :class:`InputError`; the CLI prints its message (no traceback)
and exits with status 2 before any long computation starts.
"""

from __future__ import annotations

from pathlib import Path


class InputError(Exception):
    """Bad user input: a malformed file, a missing file, an impossible value.

    ``file`` is the offending file, ``field`` the dotted key inside it (or ``None``), ``fix`` what
    the user should do.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | Path | None = None,
        field: str | None = None,
        fix: str | None = None,
    ) -> None:
        self.file = str(file) if file is not None else None
        self.field = field
        self.fix = fix
        self.detail = message
        super().__init__(self.format())

    def format(self) -> str:
        where = ""
        if self.file:
            where = self.file
            if self.field:
                where += f": {self.field}"
            where += ": "
        elif self.field:
            where = f"{self.field}: "
        text = f"{where}{self.detail}"
        if self.fix:
            text += f" (fix: {self.fix})"
        return text
