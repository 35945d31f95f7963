"""``granscalp report``: one self-contained HTML file (the answer, tables, embedded figures, provenance), parsed
and its figures decoded (real engine runs of the shared tiny campaign)."""

from __future__ import annotations

import base64
import io
import shutil
from html.parser import HTMLParser
from pathlib import Path

import matplotlib.image

from granscalp import points, report, store

from .conftest import invoke


class Parsed(HTMLParser):
    """Every image source, link target and list item's text of a page."""

    def __init__(self):
        super().__init__()
        self.images, self.links, self.items, self._item = [], [], [], None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs["src"])
        if tag in ("a", "link", "script") and (attrs.get("href") or attrs.get("src")):
            self.links.append(attrs.get("href") or attrs.get("src"))
        if tag == "li":
            self._item = ""

    def handle_data(self, data):
        if self._item is not None:
            self._item += data

    def handle_endtag(self, tag):
        if tag == "li":
            self.items.append(self._item)
            self._item = None


def parsed_report(folder: Path) -> tuple[Parsed, str]:
    result = invoke("report", str(folder))
    assert result.exit_code == 0, result.output
    text = (folder / report.REPORT_FILE).read_text()
    page = Parsed()
    page.feed(text)
    return page, text


def decoded_figures(page: Parsed) -> list:
    """Every embedded figure decoded as an image (raises if one is not a PNG)."""
    images = []
    for src in page.images:
        head, _, data = src.partition(",")
        assert head == "data:image/png;base64", head
        raw = base64.b64decode(data, validate=True)
        assert raw.startswith(b"\x89PNG\r\n\x1a\n")
        images.append(matplotlib.image.imread(io.BytesIO(raw), format="png"))
    return images


def test_a_campaign_s_report_holds_its_answer_tables_figures_and_provenance(tiny_campaign, tmp_path):
    folder = tmp_path / "c"
    shutil.copytree(tiny_campaign, folder)
    page, text = parsed_report(folder)
    assert page.links == [], "the report loads nothing from elsewhere"
    images = decoded_figures(page)
    assert len(images) >= 5  # grading curves, q/p against strain, (q/p)* and anisotropies against s, packings
    assert all(im.shape[0] > 200 and im.shape[1] > 200 for im in images)
    table = points.build(folder)
    answers = [item for item in page.items if item.startswith("(q/p)* = ")]
    assert len(answers) == len(table)
    for item, (_, row) in zip(answers, table.iterrows()):
        assert f"(q/p)* = {row['qp_star']:.3f} +- {row['qp_star_ci95']:.3f}" in item
    attrs = store.read_attrs(next(folder.glob("*/result.h5")))
    assert attrs["engine_script_sha256"] in text
    assert attrs["yade_version"] in text
    assert "sample:" in text  # the resolved config
    assert text.index("Answer") < text.index("<table") < text.index("<img")
