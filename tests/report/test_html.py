"""The HTML report: structure, self-containedness, escaping, determinism (parsed with html.parser)."""

from __future__ import annotations

import numpy as np
import pytest

from drivefreq import FRF, get_axis
from drivefreq.errors import ParameterError
from tests._htmlcheck import parse, urls_anywhere

report_mod = pytest.importorskip("drivefreq.report")
from drivefreq.report import (  # noqa: E402
    SECTION_IDS,
    Figure,
    Provenance,
    Report,
    Section,
    Table,
    build_report,
    render_html,
)

XSS = "<script>alert(1)</script>"


def _measured(seed: int = 3, *, metadata: dict | None = None) -> FRF:
    """The base-axis model plus seeded circular Gaussian noise of 5 % (test data)."""
    axis = get_axis("base")
    f = np.linspace(1.0, 50.0, 120)
    m = axis.model.frequency_response(f, output="motor-velocity")
    rng = np.random.default_rng(seed)
    std = 0.05 * np.abs(m.h)
    noise = std / np.sqrt(2) * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
    return m.replace(
        h=m.h + noise, std=std, coherence=np.full(f.size, 0.97), metadata=metadata or {"source": "synthetic"}
    )


@pytest.fixture(scope="module")
def html_doc() -> str:
    frf = _measured(metadata={"source": "bench.csv", "operator": XSS})
    return render_html(build_report(get_axis("base"), measurements=[frf], command="pytest", seed=7))


def test_report_has_its_sections_in_order_each_with_heading_and_lead(html_doc):
    s = parse(html_doc)
    assert s.sections, "no <section> found"
    assert s.sections == [i for i in SECTION_IDS if i in s.sections]
    assert {"summary", "bode", "parameters"} <= set(s.sections)
    assert s.tags.count("h2") == len(s.sections)
    assert html_doc.count('<p class="lead">') == len(s.sections)


def test_every_figure_holds_exactly_one_svg_and_no_svg_is_loose(html_doc):
    s = parse(html_doc)
    assert s.figures, "no <figure> found"
    assert all(n == 1 for n in s.figures.values()), s.figures
    assert s.svg_outside_figures == 0
    assert s.svg_total == len(s.figures)


def test_report_is_self_contained_no_urls_no_scripts(html_doc):
    s = parse(html_doc)
    assert s.external_references() == []
    assert s.scripts == 0
    assert urls_anywhere(html_doc) == []
    assert "<link" not in html_doc and "<img" not in html_doc


def test_ids_are_unique_across_all_inline_svgs(html_doc):
    s = parse(html_doc)
    assert len(s.ids) == len(set(s.ids))
    # every internal reference points at an id of the document
    targets = set(s.ids)
    for ref in s.references:
        assert ref.startswith("#") and ref[1:] in targets, ref


def test_metadata_script_value_appears_as_text_not_markup(html_doc):
    assert XSS not in html_doc
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html_doc
    s = parse(html_doc)
    assert s.scripts == 0
    assert XSS in s.all_text  # the parsed text shows the value literally


def test_user_strings_in_figure_labels_are_not_markup():
    frf = _measured(metadata={"source": XSS})
    doc = render_html(build_report(get_axis("base"), measurements=[frf]))
    assert XSS not in doc
    assert parse(doc).scripts == 0


def test_same_inputs_give_byte_identical_html():
    a = render_html(build_report(get_axis("base"), measurements=[_measured(5)], command="x", seed=1))
    b = render_html(build_report(get_axis("base"), measurements=[_measured(5)], command="x", seed=1))
    assert a == b
    c = render_html(build_report(get_axis("base"), measurements=[_measured(6)], command="x", seed=1))
    assert c != a  # and the output does depend on the data


def test_summary_shows_the_paper_eq3_transfer_function(html_doc):
    # the reference sheet's parameter set gives 26.7[0.101,44.7]/((20.5)[0.29,60.4]) (paper eq. 3)
    assert "26.7[0.101,44.7]/((20.5)[0.29,60.4])" in html_doc
    text = parse(html_doc).all_text
    assert "torsional" in text and "rigid-body" in text


def test_model_only_report_has_one_bode_figure_per_side():
    doc = render_html(build_report(get_axis("base")))
    s = parse(doc)
    assert set(s.figures) == {"bode-motor-velocity-current", "bode-load-velocity-current"}


def test_report_rejects_sections_out_of_order_or_repeated():
    prov = Provenance(version="0")
    a = Section(id="summary", title="a", lead="")
    b = Section(id="parameters", title="b", lead="")
    with pytest.raises(ParameterError, match="not in the order"):
        Report(title="t", sections=(b, a), provenance=prov)
    with pytest.raises(ParameterError, match="sections repeat"):
        Report(title="t", sections=(a, a), provenance=prov)
    with pytest.raises(ParameterError, match="section id='intro' must be one of"):
        Section(id="intro", title="x", lead="")


def test_report_rejects_duplicate_figure_keys():
    from markupsafe import Markup

    fig = Figure(key="f", caption="", svg=Markup("<svg></svg>"))
    prov = Provenance(version="0")
    with pytest.raises(ParameterError, match="figure keys repeat: f"):
        Report(
            title="t",
            provenance=prov,
            sections=(Section(id="bode", title="b", lead="", context={"figures": [fig, fig]}),),
        )


def test_figure_and_table_validate_their_content():
    from markupsafe import Markup

    with pytest.raises(ParameterError, match="svg must be Markup"):
        Figure(key="f", caption="", svg="<svg></svg>")
    with pytest.raises(ParameterError, match="svg must be Markup"):
        Figure(key="f", caption="", svg=Markup("<div>"))
    with pytest.raises(ParameterError, match="table row 0 has 1 cells but there are 2 columns"):
        Table(columns=("a", "b"), rows=(("x",),))
    with pytest.raises(ParameterError, match="numeric has 1 flags but there are 2 columns"):
        Table(columns=("a", "b"), rows=(), numeric=(True,))


def test_render_html_rejects_what_is_not_a_report():
    with pytest.raises(ParameterError, match="report must be a drivefreq.report.Report"):
        render_html({"title": "x"})


def test_build_report_rejects_measurements_that_are_not_frfs():
    with pytest.raises(ParameterError, match=r"measurements\[0\] must be an FRF"):
        build_report(get_axis("base"), measurements=[np.ones(3)])


def test_report_section_lookup_names_the_missing_section():
    rep = build_report(get_axis("base"))
    assert rep.section("summary").id == "summary"
    with pytest.raises(ParameterError, match="the report has no section 'describing'"):
        rep.section("describing")


def test_a_report_without_an_axis_describes_the_fitted_model():
    from drivefreq.errors import ParameterError as PE

    model = get_axis("base").model
    rep = build_report(None, model=model, measurements=[_measured(2)])
    facts = dict(rep.section("summary").context["facts"])
    assert "fitted to the measured FRFs" in facts["model"] and "axis" not in facts
    assert rep.title == "drivefreq report — two-inertia model"
    with pytest.raises(PE, match="build_report needs an axis, a model or measurements"):
        build_report(None)


def test_a_report_of_measurements_alone_has_no_model_but_their_bode_plots():
    rep = build_report(None, measurements=[_measured(2)])
    facts = dict(rep.section("summary").context["facts"])
    assert facts["model"] == "none: the measured FRFs as they are"
    assert rep.title == "drivefreq report — measured FRFs"
    assert [f.key for f in rep.section("bode").figures] == ["bode-motor-velocity-current"]
    assert rep.section("parameters").context["parameters"].rows == ()
    s = parse(render_html(rep))
    assert s.sections == ["summary", "bode", "parameters"]


def test_metadata_shared_by_all_frfs_is_listed_once_and_the_rest_per_frf():
    from drivefreq.report.sections import metadata_tables

    a = _measured(1, metadata={"rig": "bench 2", "amplitude_pct": "5"})
    b = _measured(2, metadata={"rig": "bench 2", "amplitude_pct": "20", "operator": "x"})
    common, per = metadata_tables([a, b])
    assert common.rows == (("rig", "bench 2"),)
    assert per.columns[0] == "key" and len(per.columns) == 3
    assert dict((r[0], r[1:]) for r in per.rows) == {"amplitude_pct": ("5", "20"), "operator": ("—", "x")}
