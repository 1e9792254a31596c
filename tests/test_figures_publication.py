"""Figures for a paper, read back from matplotlib's objects and from the files: one quantity per axes
with its unit, the scenario's thrust limits and their crossings, the laws overlaid (panels on request),
no figure numbers in titles, phi only for the laws whose target is the line of sight (spec.json read
here), --format and --figure-style (SVG parses, one PDF page per figure, bad values exit 2 with nothing
written, the manifest lists every file), and the campaign's success map binned by its sample count."""
import json
import math
import re
import tomllib
import xml.etree.ElementTree as ET

import numpy as np
import pytest

pytest.importorskip("matplotlib")

import auvpolar
from auvpolar import cli, figures

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
UNIT = re.compile(r"\(([^()]+)\)$")          # a label ending in "(unit)"
LIMITED = ROOT / "scenarios" / "campaign-section4.toml"   # Section 4 with a [plant] table


def _spec():
    return json.loads((ROOT / "generated" / "spec.json").read_text())


def _sight_laws():
    """The laws with phi among their coordinates, read from spec.json here."""
    return {law["id"] for law in _spec()["laws"] if "phi" in law["coordinates"]}


def _laws():
    return [law["id"] for law in _spec()["laws"]]


@pytest.fixture(scope="module")
def runs():
    return [(law, auvpolar.simulate(law=law, t_final=3.0).columns) for law in _laws()]


@pytest.fixture(scope="module")
def limited():
    res = [auvpolar.simulate(LIMITED, law=law, t_final=6.0) for law in _laws()]
    return res


def _is_colorbar(ax):
    return getattr(ax, "_colorbar", None) is not None


def _x_label(ax):
    """The axes' x label, or that of an axes sharing its x axis (a column of stacked axes labels the
    bottom one only)."""
    return ax.get_xlabel() or next((o.get_xlabel() for o in ax.get_shared_x_axes().get_siblings(ax)
                                    if o.get_xlabel()), "")


def assert_labelled(fig, name):
    drawn = [ax for ax in fig.axes if ax.axison]
    assert drawn, name
    for ax in drawn:
        if _is_colorbar(ax):
            assert UNIT.search(ax.get_ylabel() or ax.get_xlabel()), (name, "colorbar")
            continue
        for label in (_x_label(ax), ax.get_ylabel()):
            m = UNIT.search(label)
            assert m and m.group(1).strip(), (name, label)


def _titles(fig):
    texts = [ax.get_title() for ax in fig.axes]
    if fig._suptitle is not None:
        texts.append(fig._suptitle.get_text())
    return texts


def _data_lines(ax):
    """The lines of the data: longer than a marker or a reference line."""
    return [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]


def test_every_axes_has_units_and_no_figure_number(runs):
    figs = figures.make_figures(runs)
    assert list(figs) == list(figures.STEMS)
    for name, fig in figs.items():
        assert_labelled(fig, name)
        assert not [t for t in _titles(fig) if re.search(r"Figure\s*\d", t)], name


def test_one_quantity_per_axes_with_its_unit(runs):
    figs = figures.make_figures(runs)
    # typed from generated/spec.json's model: velocities m/s, m/s, rad/s; forces N, N, N m
    assert [ax.get_ylabel() for ax in figs["fig5_velocities"].axes] == ["u (m/s)", "v (m/s)", "r (rad/s)"]
    assert [ax.get_ylabel() for ax in figs["fig6_forces"].axes] == ["tau_u (N)", "tau_v (N)", "tau_r (N m)"]
    for stem, keys in (("fig5_velocities", "uvr"), ("fig6_forces", ("tau_u", "tau_v", "tau_r"))):
        for ax, key in zip(figs[stem].axes, keys, strict=True):
            lines = _data_lines(ax)
            assert len(lines) == len(runs)       # the laws overlaid, each its own quantity only
            for ln, (_, c) in zip(lines, runs, strict=True):
                assert np.array_equal(ln.get_ydata(), c[key])


def test_laws_overlaid_by_default_panels_on_request(runs):
    over = figures.make_figures(runs)["fig3_e"]
    assert len(over.axes) == 2
    lines = _data_lines(over.axes[0])
    assert [ln.get_label() for ln in lines] == [law for law, _ in runs]
    assert len({str(ln.get_linestyle()) for ln in lines}) == len(runs)    # apart in greyscale too
    assert len({ln.get_color() for ln in lines}) == len(runs)
    for ln, (_, c) in zip(lines, runs, strict=True):
        assert np.array_equal(ln.get_ydata(), c["e"])
    panels = figures.make_figures(runs, panels=True)["fig3_e"]
    assert len(panels.axes) == 2 * len(runs)
    assert [ax.get_title() for ax in panels.axes[:len(runs)]] == [law for law, _ in runs]


def test_phi_only_for_the_laws_whose_target_is_the_line_of_sight(runs):
    sight = _sight_laws()
    assert sight and sight != set(_laws())           # the spec has both kinds
    fig = figures.make_figures(runs)["fig4_phi"]
    for ax in fig.axes:
        assert {ln.get_label() for ln in _data_lines(ax)} == sight
    cols = dict(runs)
    for law in set(_laws()) - sight:
        assert not any(np.array_equal(ln.get_ydata(), cols[law]["phi"]) for ln in _data_lines(fig.axes[0]))
    only = [(law, c) for law, c in runs if law not in sight]
    assert "fig4_phi" not in figures.make_figures(only)


def _limits_typed():
    plant = tomllib.loads(LIMITED.read_text())["plant"]
    return {f"tau_{a}": plant[f"tau_{a}_max"] for a in "uvr"}


def test_thrust_limits_dashed_and_their_crossings_marked(limited):
    limits = _limits_typed()
    assert figures.thrust_limits(limited[0].scenario) == limits
    fig = figures.make_figures([(r.law, r.columns) for r in limited], limits=limits)["fig6_forces"]
    marked_all = 0
    for ax, (name, lim) in zip(fig.axes, limits.items(), strict=True):
        levels = sorted(float(ln.get_ydata()[0]) for ln in ax.get_lines()
                        if len(set(np.asarray(ln.get_ydata(), float))) == 1 and ln.get_marker() in ("None", "", None)
                        and len(ln.get_xdata()) == 2)
        assert levels == [-lim, 0.0, lim], name
        markers = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
        for ln, r in zip(markers, limited, strict=True):
            tau, t = np.abs(r.columns[name]), r.columns["t"]
            at = [tau[i] >= lim or math.isclose(tau[i], lim, rel_tol=1e-9) for i in range(len(t))]
            expected = [t[i] for i in range(1, len(t)) if at[i] != at[i - 1]]
            assert list(ln.get_xdata()) == expected, (name, r.law)
            marked_all += len(expected)
    assert marked_all > 0      # Section 4's start asks for more than the box: the forces sit at the limits
    legend = [t.get_text() for lg in fig.legends for t in lg.get_texts()]
    assert any("limit" in t for t in legend)


def test_no_limit_lines_without_a_plant_table(runs):
    fig = figures.make_figures(runs, limits={})["fig6_forces"]
    for ax in fig.axes:
        flat = [ln for ln in ax.get_lines() if len(ln.get_xdata()) == 2]
        assert [float(ln.get_ydata()[0]) for ln in flat] == [0.0]


def test_formats_svg_parses_pdf_has_one_page_each(tmp_path):
    one = [(_laws()[0], auvpolar.simulate(law=_laws()[0], t_final=1.0).columns)]
    figs = figures.make_figures(one, style="paper")
    stems = ("fig3_e", "fig6_forces")          # two of them: a PDF's embedded fonts cost ~0.5 s a file
    names = [n for s in stems for n in figures.save(figs[s], tmp_path / s, figures.parse_formats("png,svg,pdf"),
                                                     "paper")]
    assert names == [f"{s}.{f}" for s in stems for f in ("png", "svg", "pdf")]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)
    for s in stems:
        assert (tmp_path / f"{s}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert ET.parse(tmp_path / f"{s}.svg").getroot().tag.endswith("svg")
        pdf = (tmp_path / f"{s}.pdf").read_bytes()
        assert pdf.startswith(b"%PDF") and len(re.findall(rb"/Type\s*/Page(?![a-z])", pdf)) == 1


def test_paper_style_is_a_column_wide_with_small_fonts(runs):
    from matplotlib.text import Text
    fig = figures.make_figures(runs, style="paper")["fig3_e"]
    assert fig.get_size_inches()[0] == pytest.approx(3.5)
    assert fig._suptitle is None                 # the paper's caption says what it is
    sizes = {t.get_fontsize() for t in fig.findobj(Text) if t.get_text() and t.get_visible()}
    assert sizes and min(sizes) >= 7 and max(sizes) <= 9
    screen = figures.make_figures(runs, style="screen")["fig3_e"]
    assert screen.get_size_inches()[0] > 5 and screen._suptitle is not None


def _fail(argv, capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    return info.value.code, capsys.readouterr().err


@pytest.mark.parametrize("argv, option, allowed", [
    (["simulate", "--format", "png,jpg"], "--format", "png, svg, pdf"),
    (["simulate", "--figure-style", "print"], "--figure-style", "paper, screen"),
    (["sweep", "--law", "paper", "--vary", "k4=1:2:2", "--format", "tiff"], "--format", "png, svg, pdf"),
    (["campaign", "--samples", "4", "--vary", "e0=log:0.1:1", "--format", ","], "--format", "png, svg, pdf"),
    (["campaign", "--samples", "4", "--vary", "e0=log:0.1:1", "--figure-style", "x"], "--figure-style",
     "paper, screen")])
def test_a_bad_figure_option_exits_2_naming_it_and_writes_nothing(argv, option, allowed, tmp_path, capsys):
    out = tmp_path / "o"
    code, err = _fail([*argv, "--out", str(out)], capsys)
    assert code == 2 and f"argument {option}:" in err and allowed in err
    assert not out.exists()


def test_the_manifest_lists_every_figure_written(tmp_path):
    out = tmp_path / "o"
    assert cli.main(["simulate", "--law", _laws()[0], "--t-final", "1", "--format", "svg",
                     "--figure-style", "paper", "--no-progress", "--out", str(out)]) == 0
    assert cli.main(["sweep", "--law", _laws()[0], "--vary", "k4=2:3:2", "--t-final", "0.5", "--format", "pdf,png",
                     "--no-progress", "--out", str(out)]) == 0
    entries = json.loads((out / "manifest.json").read_text())["entries"]
    listed = {f for e in entries.values() for f in e["files"]}
    assert listed == {p.name for p in out.iterdir()} - {"manifest.json"}
    assert {f"{s}.svg" for s in figures.STEMS} <= listed
    assert not any(f.endswith(".png") and f.startswith("fig") for f in listed)
    assert {f"sweep_k4_{_laws()[0]}.{x}" for x in ("pdf", "png")} <= listed
    report = (out / "REPORT.md").read_text()
    assert "![fig3_e.svg](fig3_e.svg)" in report
    assert f"![sweep_k4_{_laws()[0]}.png]" in report and f"[sweep_k4_{_laws()[0]}.pdf]" in report
    assert "The paper's Figure 3." in report and "### Figure 3" not in report
    # a second run without figures removes those of the first
    assert cli.main(["simulate", "--law", _laws()[0], "--t-final", "1", "--no-plots", "--no-progress",
                     "--out", str(out)]) == 0
    assert not list(out.glob("fig*"))


def test_the_sweep_figure_has_units_and_no_phi_for_a_heading_law(tmp_path):
    rows = [{"value": v, "phi_end": -0.1 * v, "e_end": 0.01 * v, "e_rate": 0.5, "phi_rate": None} for v in (1., 2.)]
    for law in _laws():
        fig = figures.make_sweep(rows, "k4", law)
        assert_labelled(fig, law)
        labels = " ".join(ax.get_ylabel() for ax in fig.axes)
        assert ("phi" in labels) == (law in _sight_laws()), law
        assert fig.axes[0].get_xlabel() == "k4 (kg/s)"          # the gain's unit in generated/spec.json


# --- the campaign's figures, on folders written here without Dask (chunk.run, store.write_chunk) ---------

def _campaign(out, samples, laws="paper", conditions="ideal", t_final=6):
    from auvpolar.campaign import chunk, config, store
    cfg = config.build(LIMITED, [f"t_final={t_final}"], laws=laws, samples=samples,
                       vary=["e0=log:0.1:100", "theta0=uniform:-pi:pi"], mismatch=0.2, seed=1,
                       conditions=conditions, chunk=str(samples))
    store.create(out, cfg)
    for c in chunk.plan(cfg):
        store.write_chunk(out, c.name, chunk.run(cfg, None, c.law, c.condition, c.lo, c.hi))
    return out


def _mesh(fig):
    from matplotlib.collections import QuadMesh
    return [m for ax in fig.axes if not _is_colorbar(ax) for m in ax.collections if isinstance(m, QuadMesh)]


def test_the_success_map_bins_follow_the_sample_count(tmp_path):
    pytest.importorskip("pyarrow")
    from auvpolar.campaign import figures as cf
    from auvpolar.campaign import store
    small = cf.make_success_map(_campaign(tmp_path / "a", 100))
    large_out = _campaign(tmp_path / "b", 1000)
    large = cf.make_success_map(large_out)
    (m100,), (m1000,) = _mesh(small), _mesh(large)
    # about 5 starts per bin: floor(sqrt(100 / 5)) = 4, floor(sqrt(1000 / 5)) = 14 per axis
    assert m100.get_array().size == 4 * 4 and m1000.get_array().size == 14 * 14
    for fig in (small, large):
        assert_labelled(fig, "success_map")
        assert [ax.get_xlabel() for ax in fig.axes if not _is_colorbar(ax)] == ["e0 (m)"]
        assert [ax.get_ylabel() for ax in fig.axes if not _is_colorbar(ax)] == ["theta0 (rad)"]
        assert [t.get_text() for lg in fig.legends for t in lg.get_texts()] == ["no start"]
    # the bins without a start are the masked (hatched grey) ones: counted here from the drawn starts
    cols = store.columns_by_group(large_out, ["e0", "theta0"])[("paper", "ideal")]
    ex, ey = np.geomspace(0.1, 100, 15), np.linspace(-math.pi, math.pi, 15)
    filled = {(min(np.searchsorted(ex, x, "right") - 1, 13), min(np.searchsorted(ey, y, "right") - 1, 13))
              for x, y in zip(cols["e0"], cols["theta0"], strict=True)}
    mask = np.ma.getmaskarray(m1000.get_array()).reshape(14, 14)       # rows: theta0 bins
    assert int(mask.sum()) == 14 * 14 - len(filled) and int(mask.sum()) > 0
    assert all(not mask[j, i] for i, j in filled)


def test_arrival_times_and_envelopes_have_units(tmp_path):
    pytest.importorskip("pyarrow")
    from auvpolar.campaign import figures as cf
    out = _campaign(tmp_path / "c", 6, laws=",".join(_laws()), conditions="ideal,saturation")
    assert_labelled(cf.make_arrival_times(out), "arrival_times")
    env = cf.make_envelopes(out, runs=2)
    assert_labelled(env, "envelopes")
    sight = _sight_laws()
    n_rows = 2 + 3                       # e, |phi|, then one per force
    axes = np.array(env.axes).reshape(n_rows, len(_laws()))
    # the bands hatched, one pattern per condition, unfilled: overlaps stay apart (and in greyscale)
    bands = [c for c in axes[0, 0].collections if c.get_hatch()]
    assert len(bands) == 2 and len({c.get_hatch() for c in bands}) == 2
    assert all(c.get_facecolor().size == 0 or c.get_facecolor()[0][3] == 0 for c in bands)
    for j, law in enumerate(_laws()):
        assert axes[1, j].axison == (law in sight), law          # |phi| only for a line-of-sight law
        for i, (name, lim) in enumerate(_limits_typed().items()):
            ax = axes[2 + i, j]
            assert ax.get_ylabel().startswith(f"|{name}| (")
            assert lim in [float(ln.get_ydata()[0]) for ln in ax.get_lines() if len(ln.get_xdata()) == 2]


def test_diverged_runs_are_counted_and_left_out_of_the_envelopes(tmp_path, monkeypatch):
    pytest.importorskip("pyarrow")
    from auvpolar.campaign import figures as cf
    out = _campaign(tmp_path / "d", 4, laws=_laws()[0], conditions="ideal")
    grid_seen = []

    def fake(cfg, law, condition, runs, grid):
        grid_seen.append(grid)
        n = grid.size
        good = np.vstack([np.geomspace(1, 1e-3, n) * (k + 1) for k in range(runs)])
        bad = good.copy()
        bad[0] = np.geomspace(1, 1e60, n)                 # one run that went away
        div = np.zeros(runs, dtype=bool)
        div[0] = True
        return {name: bad for name in ("e", "|phi|", "|tau_u|", "|tau_v|", "|tau_r|")}, div

    monkeypatch.setattr(cf, "traces", fake)
    env = cf.make_envelopes(out, runs=4)
    labels = [t.get_text() for ax in env.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    assert "ideal (1 diverged, not drawn)" in labels
    top = env.axes[0]
    assert top.get_ylim()[1] < 100            # the range is the runs that did not diverge (e <= 4 m)
    assert "1 diverged, not drawn" in env._suptitle.get_text()


def test_simulate_panels_draws_a_column_per_law(tmp_path):
    """simulate --panels: fig3_e's SVG holds one axes per law and scale (2 x laws), against 2 overlaid."""
    import xml.etree.ElementTree as ET
    laws = ",".join(_laws()[:2])

    def axes_in(out):
        root = ET.parse(out / "fig3_e.svg").getroot()
        return sum(1 for g in root.iter("{http://www.w3.org/2000/svg}g") if (g.get("id") or "").startswith("axes_"))
    for flag, want in (([], 2), (["--panels"], 4)):
        out = tmp_path / ("p" if flag else "o")
        assert cli.main(["simulate", "--law", laws, "--t-final", "1", "--format", "svg", *flag, "--no-progress",
                         "--out", str(out)]) == 0
        assert axes_in(out) == want, flag
