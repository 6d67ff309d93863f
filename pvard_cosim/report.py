"""A report written once and read twice: as Markdown in a terminal (``summary.md``) and as one
HTML page a person opens (``index.html``). The page is self-contained: its style inline, no
script, no font or library from a network; figures and data are files beside it, linked
relatively, so the folder can be moved, zipped or opened from the file system."""

import html
import re
from dataclasses import dataclass, field
from pathlib import Path

from .support.files import write_text

STYLE = """
body { font: 15px/1.5 system-ui, sans-serif; max-width: 62rem; margin: 2rem auto; padding: 0 1rem; color: #222; }
h1 { font-size: 1.6rem; } h2 { font-size: 1.25rem; margin-top: 2.2rem; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.8rem 0; } th, td { border: 1px solid #ccc; padding: 0.2rem 0.5rem; }
th { background: #f3f3f3; text-align: left; } td { font-variant-numeric: tabular-nums; }
figure { margin: 1rem 0; } img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: 0.9rem; color: #444; } code { background: #f5f5f5; padding: 0 0.2rem; }
nav a { margin-right: 0.8rem; } .answer { font-size: 1.05rem; border-left: 4px solid #262; padding-left: 0.6rem; } .verdict-disputed { color: #a33; } .verdict-reproduced { color: #262; }
"""

LINK = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")
CODE = re.compile(r"`([^`]+)`")
STRONG = re.compile(r"\*\*([^*]+)\*\*")
EMPHASIS = re.compile(r"(?<![*\w])\*([^*\s][^*]*[^*\s])\*(?![*\w])")


def inline(text):
    """Markdown's inline `code`, [label](href), **strong** and *emphasis* as HTML, everything else
    escaped."""
    parts, last = [], 0
    for match in re.finditer(f"{CODE.pattern}|{LINK.pattern}|{STRONG.pattern}|{EMPHASIS.pattern}", text):
        parts.append(html.escape(text[last:match.start()]))
        code, label, href, strong, emphasis = match.groups()
        parts.append(f"<code>{html.escape(code)}</code>" if code is not None else
                     f'<a href="{html.escape(href, quote=True)}">{html.escape(label)}</a>' if label is not None else
                     f"<strong>{html.escape(strong)}</strong>" if strong is not None else
                     f"<em>{html.escape(emphasis)}</em>")
        last = match.end()
    return "".join(parts) + html.escape(text[last:])


@dataclass
class Report:
    """Blocks in reading order; :meth:`markdown` and :meth:`html` render the same content."""

    title: str
    blocks: list = field(default_factory=list)

    def heading(self, text):
        self.blocks.append(("heading", text))

    def text(self, text):
        self.blocks.append(("text", text))

    def answer(self, text):
        """A sentence a reader acts on (a rig's recommendation): the study's report opens with these."""
        self.blocks.append(("answer", text))

    def table(self, header, rows, verdicts=None):
        """``rows`` of cells (strings); ``verdicts``: the column whose words colour the row's cell."""
        self.blocks.append(("table", (list(header), [list(map(str, r)) for r in rows], verdicts)))

    def figure(self, path, caption, data=None):
        """An image (a path relative to the report) with its caption and, if given, its data file."""
        self.blocks.append(("figure", (Path(path).as_posix(), caption, data and Path(data).as_posix())))

    def files(self, paths):
        self.blocks.append(("files", [Path(p).as_posix() for p in paths]))

    def markdown(self):
        lines = [f"# {self.title}", ""]
        for kind, content in self.blocks:
            if kind == "heading":
                lines += [f"## {content}", ""]
            elif kind in ("text", "answer"):
                lines += [content, ""]
            elif kind == "table":
                header, rows, _ = content
                lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
                lines += ["| " + " | ".join(row) + " |" for row in rows] + [""]
            elif kind == "figure":
                path, caption, data = content
                lines += [f"- {caption}: `{path}`" + (f", data `{data}`" if data else ""), ""]
            elif kind == "files":
                lines += [f"- `{p}`" for p in content] + [""]
        return "\n".join(lines).rstrip() + "\n"

    def html(self):
        headings = [c for k, c in self.blocks if k == "heading"]
        body = [f"<h1>{html.escape(self.title)}</h1>",
                "<nav>" + "".join(f'<a href="#{_anchor(h)}">{html.escape(h)}</a>' for h in headings) + "</nav>"]
        for kind, content in self.blocks:
            if kind == "heading":
                body.append(f'<h2 id="{_anchor(content)}">{html.escape(content)}</h2>')
            elif kind == "text":
                body.append(f"<p>{inline(content)}</p>")
            elif kind == "answer":
                body.append(f'<p class="answer">{inline(content)}</p>')
            elif kind == "table":
                body.append(_table(*content))
            elif kind == "figure":
                path, caption, data = content
                link = f' (<a href="{html.escape(data, quote=True)}">data</a>)' if data else ""
                body.append(f'<figure><img src="{html.escape(path, quote=True)}" alt="{html.escape(caption, quote=True)}">'
                            f"<figcaption>{inline(caption)}{link}</figcaption></figure>")
            elif kind == "files":
                body.append("<ul>" + "".join(f'<li><a href="{html.escape(p, quote=True)}">{html.escape(p)}</a></li>'
                                             for p in content) + "</ul>")
        return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
                f"<title>{html.escape(self.title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
                + "\n".join(body) + "\n</body>\n</html>\n")

    def write(self, folder):
        """``summary.md`` and ``index.html`` in ``folder``; returns their paths."""
        folder = Path(folder)
        paths = folder / "summary.md", folder / "index.html"
        write_text(paths[0], self.markdown())
        write_text(paths[1], self.html())
        return paths


def _anchor(text):
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def _table(header, rows, verdicts):
    head = "".join(f"<th>{inline(h)}</th>" for h in header)
    cells = []
    for row in rows:
        tds = []
        for k, cell in enumerate(row):
            word = cell.split(":")[0].split()[0].lower() if k == verdicts and cell else ""
            css = f' class="verdict-{word}"' if word in ("reproduced", "disputed", "inferred") else ""
            tds.append(f"<td{css}>{inline(cell)}</td>")
        cells.append("<tr>" + "".join(tds) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(cells)}</tbody></table>"
