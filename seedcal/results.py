"""What every results object shares, in the manner of statsmodels' results classes: ``str()``
is ``.summary()``, and a notebook shows that summary as preformatted text unless the class
draws its own HTML (``_repr_html_``)."""
from __future__ import annotations

import html

__all__ = ["SummaryMixin"]


class SummaryMixin:
    """Base of the results objects: needs a ``summary() -> str``."""

    __slots__ = ()

    def __str__(self) -> str:
        return self.summary()

    def _repr_html_(self) -> str:
        return f"<pre>{html.escape(self.summary())}</pre>"
