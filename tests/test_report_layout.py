"""The report as people read it: a table of contents whose every link lands on a heading, p-value
cells that do not wrap, tables that scroll inside their box on a phone, and per-minute figures on
whole-minute ticks with the legend clear of the lines."""

from __future__ import annotations

import re
from types import SimpleNamespace

from mad_data.report.document import (
    Column,
    Formats,
    Paragraph,
    Section,
    Table,
    outline,
    render_html,
    render_markdown,
    slug,
)


def _sections() -> list[Section]:
    cohort = Section("cohort", "Cohort: driving styles of the human drivers")
    cohort.add(Paragraph("text"))
    evaluation = Section("evaluation", "Evaluation: the agents in CARLA")
    evaluation.heading("Collisions")
    evaluation.add(
        Table("mixed", "Fixed effects", [Column("term", "term", "text"), Column("p", "p", "p")], [["a", 1e-9]])
    )
    evaluation.heading("Questionnaire 2: scores (0–10)")
    humaneval = Section("humaneval", "Human evaluation")
    humaneval.heading("Collisions")  # the same sub-heading twice: two anchors
    return [cohort, evaluation, humaneval]


def test_every_contents_link_of_the_html_lands_on_a_heading_and_every_heading_is_listed():
    page = render_html("r", [], _sections(), Formats(), {})
    nav = page[page.index('<nav class="contents" id="contents">') : page.index("</nav>")]
    links = re.findall(r'href="#([^"]+)"', nav)
    headings = re.findall(r'<h[23] id="([^"]+)"', page)
    assert (
        links
        == headings
        == [
            "cohort-driving-styles-of-the-human-drivers",
            "evaluation-the-agents-in-carla",
            "collisions",
            "questionnaire-2-scores-010",
            "human-evaluation",
            "collisions-1",
        ]
    )
    assert len(set(re.findall(r'id="([^"]+)"', page))) == len(re.findall(r'id="([^"]+)"', page))  # ids unique
    assert '<span id="evaluation"></span>' in page  # the old section anchors keep working
    assert page.count('<a class="top" href="#contents">contents</a>') == 6
    # sub-headings nest under their section
    assert '<li><a href="#evaluation-the-agents-in-carla">Evaluation: the agents in CARLA</a>\n<ol>' in nav


def test_the_markdown_contents_use_the_anchors_of_its_headings():
    text = render_markdown("r", [], _sections(), Formats())
    contents = text[text.index("## Contents") : text.index("## Cohort")]
    assert "- [Evaluation: the agents in CARLA](#evaluation-the-agents-in-carla)\n  - [Collisions](#collisions)" in (
        contents
    )
    headings = re.findall(r"^#{2,3} (.+)$", text, flags=re.M)
    assert [slug(h) for h in headings if h != "Contents"] == [
        "cohort-driving-styles-of-the-human-drivers",
        "evaluation-the-agents-in-carla",
        "collisions",
        "questionnaire-2-scores-010",
        "human-evaluation",
        "collisions",
    ]
    assert [a for _, _, a in outline(_sections())][-1] == "collisions-1"


def test_p_value_cells_do_not_wrap_and_tables_scroll_inside_their_box():
    page = render_html("r", [], _sections(), Formats(), {})
    assert '<td class="n p">&lt; 0.001</td>' in page
    css = page[page.index("<style>") : page.index("</style>")]
    assert "td.n,td.p{white-space:nowrap}" in css
    assert '<div class="wide">\n<table id="tab-mixed">' in page and ".wide{overflow-x:auto" in css
    assert '<meta name="viewport" content="width=device-width, initial-scale=1">' in page


def _conditions():
    return [
        {
            "condition": code,
            "per_minute": [{"minute": k, "mean_speed_mps": 5.0 + k * 0.3 + i} for k in range(3)],
        }
        for i, code in enumerate(["DC", "DN", "DR", "FC", "FN", "FR", "MC", "MR"])
    ]


def test_per_minute_figures_have_whole_minute_ticks_and_a_legend_beside_the_lines():
    from mad_data.evaluate.figures import per_minute_figure

    figure = per_minute_figure(_conditions(), SimpleNamespace(minute_s=60.0), "simulator time", "mean_speed_mps")
    figure.canvas.draw()
    axis = figure.axes[0]
    low, high = axis.get_xlim()
    ticks = [t for t in axis.get_xticks() if low <= t <= high]
    assert ticks == [1.0, 2.0, 3.0]
    assert [t.get_text() for t in axis.get_xticklabels() if low <= t.get_position()[0] <= high] == ["1", "2", "3"]
    assert axis.get_xlabel() == "simulator time: minute (1 = the first 60 s)"
    legend = axis.get_legend()
    assert [t.get_text() for t in legend.get_texts()] == ["DC", "DN", "DR", "FC", "FN", "FR", "MC", "MR"]
    renderer = figure.canvas.get_renderer()
    box, frame = legend.get_window_extent(renderer), axis.get_window_extent(renderer)
    assert box.x0 >= frame.x1  # right of the axes: it covers no line
    assert box.x1 <= figure.bbox.x1  # and inside the figure


def test_integer_ticks_on_a_fractional_range():
    from mad_data.core.figures import new_figure
    from mad_data.evaluate.figure_style import integer_ticks

    figure = new_figure(4, 3)
    axis = figure.add_subplot(1, 1, 1)
    axis.plot([0.5, 1.5, 2.5], [1, 2, 3])
    integer_ticks(axis)
    figure.canvas.draw()
    assert all(float(t).is_integer() for t in axis.get_xticks())
