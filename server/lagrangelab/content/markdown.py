"""Markdown to HTML, as every lesson text is rendered: CommonMark, tables, ``$…$`` math.

The math is not typeset here: it is marked (``<span class="math inline">``, ``<div
class="math block">``) for KaTeX on the page.

>>> render_inline("the mass $m$")
'the mass <span class="math inline">m</span>'
>>> feedback_html("Check $x < 1$ & try again")
'Check <span class="math inline">x &lt; 1</span> &amp; try again'
"""

from __future__ import annotations

import html
import re

from markdown_it import MarkdownIt
from mdit_py_plugins.dollarmath import dollarmath_plugin

__all__ = ["MD", "feedback_html", "math_html", "render_inline", "render_markdown"]

MD = (
    MarkdownIt("commonmark", {"html": False})
    .use(dollarmath_plugin, allow_space=True, double_inline=True)
    .enable("table")
)


def render_markdown(text: str) -> str:
    return MD.render(text)


def render_inline(text: str) -> str:
    return MD.renderInline(str(text))


_DOLLARS = re.compile(r"\$([^$]+)\$")


def feedback_html(text: str, *, markdown: bool = False) -> str:
    """A check's feedback as HTML: the instructor's own messages (``markdown``) as inline
    Markdown like the hints; the checker's sentences as plain text with their ``$…$``
    math marked (a parse error quotes the student's input, which is no Markdown)."""
    if markdown:
        return render_inline(text)
    out, last = [], 0
    for m in _DOLLARS.finditer(text):
        out.append(html.escape(text[last : m.start()]))
        out.append(math_html(m.group(1), display=False))
        last = m.end()
    out.append(html.escape(text[last:]))
    return "".join(out)


def math_html(tex: str, *, display: bool = True) -> str:
    tag = ("div", "block") if display else ("span", "inline")
    return f'<{tag[0]} class="math {tag[1]}">{html.escape(tex)}</{tag[0]}>'
