"""Helpers every twr package shares, below all of them: the user-error type
(:mod:`~twr.common.errors`), atomic files and output checks (:mod:`~twr.common.files`),
and reports (:mod:`~twr.common.reporting`: Markdown to one self-contained HTML, JSON of
numpy values, the figures' style).  They import no other twr package."""
