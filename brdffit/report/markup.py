"""The report's document: one list of blocks (headings, paragraphs, code, lists, tables, figures) written as
GitHub Markdown and as self-contained HTML (figures embedded as base64 PNG)."""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

_INLINE = [
    (re.compile(r"`([^`]+)`"), r"<code>\1</code>"),
    (re.compile(r"\*\*([^*]+)\*\*"), r"<strong>\1</strong>"),
    (re.compile(r"(?<![*\w])\*([^*\s](?:[^*]*[^*\s])?)\*(?![*\w])"), r"<em>\1</em>"),
    (re.compile(r"\[([^\]]+)\]\(([^)]+)\)"), r'<a href="\2">\1</a>'),
]


def _inline_html(text: str) -> str:
    s = html.escape(text, quote=False)
    for rx, rep in _INLINE:
        s = rx.sub(rep, s)
    return s


class Doc:
    """Blocks in order; `to_md` and `to_html` write the same content (inline `code`, **bold**, *emphasis* and
    [links](url) are the only inline markup)."""

    def __init__(self):
        self.blocks: list[tuple] = []

    def h(self, level: int, text: str):
        self.blocks.append(("h", level, text))

    def p(self, text: str):
        self.blocks.append(("p", text))

    def code(self, text: str):
        self.blocks.append(("code", text))

    def ul(self, items):
        items = list(items)
        if items:
            self.blocks.append(("ul", items))

    def table(self, header, rows, align=None):
        self.blocks.append(("table", list(header), [list(r) for r in rows], align))

    def img(self, relpath: str, caption: str):
        self.blocks.append(("img", relpath, caption))

    def to_md(self) -> str:
        out = []
        for b in self.blocks:
            kind = b[0]
            if kind == "h":
                out.append("#" * b[1] + " " + b[2])
            elif kind == "p":
                out.append(b[1])
            elif kind == "code":
                out.append("```\n" + b[1] + "\n```")
            elif kind == "ul":
                out.append("\n".join(f"- {it}" for it in b[1]))
            elif kind == "table":
                header, rows, align = b[1], b[2], b[3] or ["l"] + ["r"] * (len(b[1]) - 1)
                cell = lambda x: str(x).replace("|", "\\|")
                lines = ["| " + " | ".join(cell(h) for h in header) + " |",
                         "|" + "|".join("---:" if a == "r" else ":---" for a in align) + "|"]
                lines += ["| " + " | ".join(cell(x) for x in r) + " |" for r in rows]
                out.append("\n".join(lines))
            elif kind == "img":
                out.append(f"![{b[2]}]({b[1]})\n\n*{b[2]}*")
        return "\n\n".join(out) + "\n"

    def to_html(self, root: Path, title: str) -> str:
        body = []
        for b in self.blocks:
            kind = b[0]
            if kind == "h":
                body.append(f"<h{b[1]}>{_inline_html(b[2])}</h{b[1]}>")
            elif kind == "p":
                body.append(f"<p>{_inline_html(b[1])}</p>")
            elif kind == "code":
                body.append(f"<pre>{html.escape(b[1])}</pre>")
            elif kind == "ul":
                body.append("<ul>" + "".join(f"<li>{_inline_html(it)}</li>" for it in b[1]) + "</ul>")
            elif kind == "table":
                header, rows, align = b[1], b[2], b[3] or ["l"] + ["r"] * (len(b[1]) - 1)
                st = lambda a: ' class="r"' if a == "r" else ""
                head = "".join(f"<th{st(a)}>{_inline_html(str(h))}</th>" for h, a in zip(header, align, strict=True))
                # in a box of its own that scrolls sideways: a table of 20 models is wider than the page
                t = ['<div class="wide"><table><thead><tr>' + head + "</tr></thead><tbody>"]
                for r in rows:
                    t.append("<tr>" + "".join(f"<td{st(a)}>{_inline_html(str(x))}</td>"
                                              for x, a in zip(r, align, strict=True)) + "</tr>")
                body.append("".join(t) + "</tbody></table></div>")
            elif kind == "img":
                data = base64.b64encode((root / b[1]).read_bytes()).decode("ascii")
                body.append(f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(b[2])}">'
                            f"<figcaption>{_inline_html(b[2])}</figcaption></figure>")
        css = ("body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1180px;"
               "margin:2em auto;padding:0 1em;line-height:1.45;color:#222}table{border-collapse:collapse;"
               "margin:0;font-size:0.88em}th,td{border:1px solid #ccc;padding:3px 7px}th{background:#f2f2f2}"
               ".wide{overflow-x:auto;margin:1em 0}td:first-child{position:sticky;left:0;background:#fff}"
               "th:first-child{position:sticky;left:0}"
               ".r{text-align:right}pre{background:#f6f6f6;padding:0.8em;overflow-x:auto}img{max-width:100%}"
               "figure{margin:1.2em 0}figcaption{font-size:0.9em;color:#555}code{background:#f3f3f3;"
               "padding:0 3px}")
        return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                f"<title>{html.escape(title)}</title><style>{css}</style></head><body>\n"
                + "\n".join(body) + "\n</body></html>\n")
