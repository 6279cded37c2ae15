"""What every results object shares, in the manner of statsmodels' results classes: ``str()``
is ``.summary()``, and a notebook shows that summary as preformatted text unless the class
draws its own HTML (``_repr_html_``). A stage's result file (`ResultFile`) is its ``to_dict()``
as strict JSON, written atomically and read back by `read_result`."""
from __future__ import annotations

import html
import json
import os
from pathlib import Path

from seedcal.atomic import write_text
from seedcal.errors import InputError
from seedcal.jsonio import dumps

__all__ = ["SummaryMixin", "ResultFile", "read_result", "records"]


class SummaryMixin:
    """Base of the results objects: needs a ``summary() -> str``."""

    __slots__ = ()

    def __str__(self) -> str:
        return self.summary()

    def _repr_html_(self) -> str:
        return f"<pre>{html.escape(self.summary())}</pre>"


class ResultFile(SummaryMixin):
    """A stage's result: its text is ``summary()``; `write` puts ``to_dict()`` as strict JSON,
    atomically, in the file ``FILE_NAME`` of its ``directory`` (`read_result` reads it back)."""

    FILE_NAME = ""   # set by each result class

    def write(self, path: str | os.PathLike | None = None) -> Path:
        """Write the result (strict JSON) atomically; by default ``FILE_NAME`` in its folder."""
        path = Path(path) if path is not None else Path(self.directory) / self.FILE_NAME
        return write_text(path, dumps(self.to_dict(), indent=2) + "\n")


def read_result(path: Path, what: str) -> dict:
    """A result file (`ResultFile.write`) as a dict; an unreadable one is an InputError naming it."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: not a {what} ({exc})") from None


def records(df) -> list:
    """A table (pandas DataFrame) as JSON-able rows: missing cells (NaN, NA) become None."""
    df = df.astype(object)
    return df.where(df.notna(), None).to_dict(orient="records")
