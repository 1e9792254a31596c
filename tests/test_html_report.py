"""report.html in a real headless Chromium, offline: the page loads from file:// with the network
switched off and asks for nothing but file: and data:, logs no console error, draws its Plotly plots
and its MathML, shows a point's values on hover, hides a law from its legend, and a campaign's success
map lists a cell's runs on click, as many as pandas finds in that cell of the Parquet rows. Small real
runs: a simulate of the generated laws over 2 s and a sweep into the same folder, a campaign of 24
starts per law on a LocalCluster (some keep station, some do not), make certify's two campaigns; the
expected values are read here from the CSV and Parquet files."""
import csv
import json
import math
import os
import re
import shutil
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("plotly")
pytest.importorskip("latex2mathml")

from auvpolar import cli, manifest

ROOT = Path(__file__).resolve().parents[1]
BROWSER = pytest.mark.needs("chromium", "chromedriver")
WIDTH, HEIGHT = 1280, 800


# ---- the browser

@pytest.fixture(scope="module")
def browser():
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service
    opts = webdriver.ChromeOptions()
    opts.binary_location = shutil.which("chromium")
    # no proxy and no name resolution on top of the offline emulation (load()): nothing can leave
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              f"--window-size={WIDTH},{HEIGHT}", "--proxy-server=127.0.0.1:9", "--host-resolver-rules=MAP * ~NOTFOUND",
              "--disable-background-networking", "--no-first-run"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=opts)
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                           {"width": WIDTH, "height": HEIGHT, "deviceScaleFactor": 1, "mobile": False})
    driver.execute_cdp_cmd("Network.enable", {})
    driver.execute_cdp_cmd("Network.emulateNetworkConditions",
                           {"offline": True, "latency": 0, "downloadThroughput": 0, "uploadThroughput": 0})
    yield driver
    driver.quit()


def load(driver, path):
    """Open `path`, wait for every Plotly plot to be drawn; (the URLs asked for, the console's errors)."""
    driver.get_log("performance")
    driver.get_log("browser")
    driver.get(path.resolve().as_uri())
    deadline = time.monotonic() + 60
    while not driver.execute_script(
            "const p = [...document.querySelectorAll('.js-plotly-plot')];"
            "return p.length > 0 && p.every((g) => g._fullLayout && g.querySelector('.main-svg'));"):
        assert time.monotonic() < deadline, "the plots were not drawn within 60 s"
        time.sleep(0.2)
    urls = [json.loads(e["message"])["message"]["params"]["request"]["url"] for e in driver.get_log("performance")
            if json.loads(e["message"])["message"]["method"] == "Network.requestWillBeSent"]
    errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    return urls, errors


def png_size(data):
    """(width, height) from a PNG's IHDR chunk, the first after the 8-byte signature."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def screenshot(driver, tmp_path, name):
    data = driver.get_screenshot_as_png()
    (tmp_path / f"{name}.png").write_bytes(data)
    if os.environ.get("CI", "").lower() in ("true", "1", "yes"):       # kept with CI's outputs
        (ROOT / "out").mkdir(exist_ok=True)
        (ROOT / "out" / f"report-html-{name}.png").write_bytes(data)
    return data


def mouse(driver, kind, x, y):
    """A real input event at viewport pixel (x, y): moved, or a left press and release (a click)."""
    if kind == "move":
        driver.execute_cdp_cmd("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": x, "y": y})
        return
    for t in ("mousePressed", "mouseReleased"):
        driver.execute_cdp_cmd("Input.dispatchMouseEvent",
                               {"type": t, "x": x, "y": y, "button": "left", "buttons": 1, "clickCount": 1})


# the viewport pixel of a data point (x, y) of plot `div` in subplot `sub` ("xy", "x2y2", ...): from the
# subplot's drawn area (its drag rectangle) and its axes' ranges as the plot reports them (log axes in log10)
PIXEL_JS = """
const [div, sub, x, y] = arguments;
const gd = document.getElementById(div);
gd.scrollIntoView({block: "center"});
const rect = gd.querySelector('.nsewdrag[data-subplot="' + sub + '"]').getBoundingClientRect();
const m = sub.match(/^x(\\d*)y(\\d*)$/);
const xa = gd._fullLayout["xaxis" + m[1]], ya = gd._fullLayout["yaxis" + m[2]];
const lin = (ax, v) => ax.type === "log" ? Math.log10(v) : v;
const fx = (lin(xa, x) - xa.range[0]) / (xa.range[1] - xa.range[0]);
const fy = (lin(ya, y) - ya.range[0]) / (ya.range[1] - ya.range[0]);
return [rect.left + fx * rect.width, rect.bottom - fy * rect.height];
"""


# ---- a run folder: simulate, then a sweep into it

@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("html") / "out"
    assert cli.main(["simulate", "--law", "paper,corrected,cartesian", "--t-final", "2", "--no-plots",
                     "--no-progress", "--out", str(out)]) == 0
    assert cli.main(["sweep", "--law", "paper", "--vary", "k4=1.5:3:4", "--t-final", "2", "--no-plots",
                     "--no-progress", "--out", str(out)]) == 0
    return out


def trajectory(path):
    with open(path, newline="") as fh:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def test_the_page_is_listed_in_the_manifest_by_both_commands(run_folder):
    entries = manifest.read(run_folder)
    assert "report.html" in entries["simulate"]["files"] and "report.html" in entries["sweep"]["files"]
    assert not [p for p in run_folder.iterdir() if p.name.startswith(".")]          # no temporary file left
    text = (run_folder / "report.html").read_text(encoding="utf-8")
    # plotly.js inlined once, and no script or stylesheet from anywhere else
    assert text.count("<script>") >= 2 and not re.search(r"<(script|link)[^>]+(src|href)=", text)
    assert text.count("Plotly.newPlot") == 7 and len(re.findall(r"plotly\.js v\d", text)) == 1


@pytest.fixture(scope="module")
def run_page(browser, run_folder):
    """The run folder's page loaded once for the tests below (the legend's test, which changes it, last)."""
    return load(browser, run_folder / "report.html")


def on(driver, path):
    """The page `path` in the browser: loaded again when another test left another page there."""
    if driver.current_url != path.resolve().as_uri():
        load(driver, path)


@BROWSER
def test_the_page_loads_offline_with_its_plots_and_maths(browser, run_page, tmp_path):
    urls, errors = run_page
    assert urls and all(u.startswith(("file:", "data:")) for u in urls), urls
    assert errors == [], errors
    # every plot drawn, with points in it: the runs' seven figures and the sweep's
    drawn = browser.execute_script(
        "return [...document.querySelectorAll('.js-plotly-plot')].map((g) => [g.id, "
        "g.querySelectorAll('.main-svg path.js-line, .main-svg .point').length])")
    assert {d for d, _ in drawn} == {"fig-e", "fig-phi", "fig-velocities", "fig-forces", "fig-path", "fig-lyapunov",
                                     "fig-sweep"}
    assert all(n > 0 for _, n in drawn), drawn
    # the verdicts' MathML is laid out as maths: a box of its own, a fraction's numerator above its denominator
    proofs = json.loads((ROOT / "generated" / "proofs.json").read_text())["obligations"]
    maths = browser.execute_script(
        "return [...document.querySelectorAll('#verdicts math')].map((m) => m.getBoundingClientRect())"
        ".map((r) => [r.width, r.height])")
    with_latex = sum(bool(ob["claim"].get("latex")) + bool((ob.get("residual") or {}).get("latex")) for ob in proofs)
    assert len(maths) == with_latex and all(w > 0 and h > 0 for w, h in maths)
    frac = browser.execute_script(
        "const f = document.querySelector('#verdicts mfrac');"
        "return [f.children[0].getBoundingClientRect().bottom, f.children[1].getBoundingClientRect().top]")
    assert frac[0] <= frac[1] + 0.5, frac
    assert png_size(screenshot(browser, tmp_path, "run")) == (WIDTH, HEIGHT)


@BROWSER
def test_hovering_a_point_shows_its_values(browser, run_page, run_folder):
    on(browser, run_folder / "report.html")
    row = trajectory(run_folder / "trajectory_cartesian.csv")[150]        # t = 1.5 s, apart from the other laws
    x, y = browser.execute_script(PIXEL_JS, "fig-e", "xy", row["t"], row["e"])
    deadline = time.monotonic() + 10
    text = ""
    while "cartesian" not in text:
        assert time.monotonic() < deadline, f"no hover label at ({x:.0f}, {y:.0f}): {text!r}"
        mouse(browser, "move", x + 0.5, y)
        mouse(browser, "move", x, y)
        text = browser.execute_script("const h = document.querySelector('#fig-e .hoverlayer');"
                                      "return h ? h.textContent : ''")
    t_shown = float(re.search(r"t = ([-0-9.e+]+) s", text).group(1))
    e_shown = float(re.search(r"e = ([-0-9.e+]+) m", text).group(1))
    assert t_shown == pytest.approx(row["t"], rel=1e-4) and e_shown == pytest.approx(row["e"], rel=1e-5), text


@BROWSER
def test_a_law_clicked_in_the_legend_is_hidden_in_every_row(browser, run_page, run_folder):
    on(browser, run_folder / "report.html")
    count = "return document.querySelectorAll('#fig-velocities .main-svg path.js-line').length"
    before = browser.execute_script(count)
    x, y = browser.execute_script(
        "const g = document.getElementById('fig-velocities'); g.scrollIntoView({block: 'center'});"
        "const t = [...g.querySelectorAll('.legendtext')].find((e) => e.textContent === 'paper');"
        "const r = t.getBoundingClientRect(); return [r.left + r.width / 2, r.top + r.height / 2]")
    mouse(browser, "click", x, y)
    time.sleep(0.5)
    hidden = browser.execute_script("return document.getElementById('fig-velocities').data"
                                    ".filter((d) => d.visible === 'legendonly').map((d) => d.legendgroup)")
    assert hidden == ["paper"] * 3                                       # u, v and r
    assert browser.execute_script(count) == before - 3


def test_without_plotly_the_commands_run_and_say_so_once(tmp_path):
    """plotly made unimportable in a child process: simulate exits 0, writes the rest, names the extra once."""
    code = ("import sys; sys.modules['plotly'] = None; from auvpolar import cli; "
            "sys.exit(cli.main(sys.argv[1:]))")
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-c", code, "simulate", "--law", "cartesian", "--t-final", "0.5",
                           "--no-plots", "--no-progress", "--out", str(out)], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if "report.html" in ln]
    assert lines == ["auvpolar simulate: warning: no plotly, so no report.html (pip install 'auvpolar[report]')"]
    assert not (out / "report.html").exists() and (out / "REPORT.md").is_file()
    assert "report.html" not in manifest.read(out)["simulate"]["files"]


# ---- a campaign folder

LAWS, VARY = "paper,cartesian", ["e0=log:0.1:100", "theta0=uniform:-pi:pi"]


@pytest.fixture(scope="module")
def campaign_folder(tmp_path_factory):
    pytest.importorskip("distributed")
    out = tmp_path_factory.mktemp("html-campaign") / "camp"
    assert cli.main(["campaign", "--scenario", str(ROOT / "scenarios" / "campaign-section4.toml"), "--law", LAWS,
                     "--samples", "24", *sum((["--vary", v] for v in VARY), []), "--seed", "3", "--conditions",
                     "ideal", "--set", "t_final=8", "--set", "hold_time=2", "--workers", "1", "--chunk", "12",
                     "--no-progress", "--no-plots", "--out", str(out)]) == 0
    return out


def cell_counts(out, law, condition):
    """Each success-map cell's rows, counted here with pandas: the map's grid (floor(sqrt(N / 5)) bins
    per axis over the drawn ranges of e0, log-spaced, and theta0) from campaign.json's --vary,
    numpy.histogram2d's bins."""
    import pandas as pd
    rows = pd.read_parquet(out / "chunks")
    rows = rows[(rows["law"] == law) & (rows["condition"] == condition)]
    vary = {v["key"]: v for v in json.loads((out / "campaign.json").read_text())["campaign"]["vary"]}
    n = json.loads((out / "campaign.json").read_text())["campaign"]["samples"]
    bins = max(2, min(20, int(np.floor(np.sqrt(n / 5)))))
    ex = np.geomspace(vary["e0"]["lo"], vary["e0"]["hi"], bins + 1)
    ey = np.linspace(vary["theta0"]["lo"], vary["theta0"]["hi"], bins + 1)
    counts, _, _ = np.histogram2d(rows["e0"], rows["theta0"], bins=[ex, ey])
    return rows, ex, ey, counts


def click_cell(browser, ex, ey, i, j):
    """Click the centre of cell (i, j) of the cartesian panel, the map's second (laws across,
    conditions down), and let the listing be written."""
    x, y = browser.execute_script(PIXEL_JS, "fig-success-map", "x2y2", math.sqrt(ex[i] * ex[i + 1]),
                                  (ey[j] + ey[j + 1]) / 2)
    mouse(browser, "move", x, y)
    mouse(browser, "click", x, y)
    time.sleep(0.5)


@BROWSER
@pytest.mark.slow
def test_a_clicked_cell_lists_its_runs(browser, campaign_folder, tmp_path):
    urls, errors = load(browser, campaign_folder / "report.html")
    assert all(u.startswith(("file:", "data:")) for u in urls) and errors == [], (urls, errors)
    rows, ex, ey, counts = cell_counts(campaign_folder, "cartesian", "ideal")
    i, j = np.unravel_index(np.argmax(counts), counts.shape)
    assert counts[i, j] >= 2
    click_cell(browser, ex, ey, i, j)
    listed = browser.execute_script(
        "return [...document.querySelectorAll('#cell-runs tbody tr')]"
        ".map((r) => [...r.cells].map((c) => c.textContent))")
    caption = browser.execute_script("return document.getElementById('cell-runs-caption').textContent")
    assert caption.startswith("cartesian, ideal") and caption.endswith(f": {int(counts[i, j])} runs"), caption
    assert len(listed) == counts[i, j]
    inside = rows[(rows["e0"] >= ex[i]) & (rows["e0"] < ex[i + 1]) & (rows["theta0"] >= ey[j])
                  & (rows["theta0"] < ey[j + 1])].sort_values("index")
    assert [int(r[0]) for r in listed] == inside["index"].tolist()
    assert [float(r[1]) for r in listed] == pytest.approx(inside["e0"].tolist(), rel=1e-5)
    assert [r[3] for r in listed] == inside["status"].tolist()
    t_listed = [math.nan if r[4] == "-" else float(r[4]) for r in listed]
    t_rows = inside["t_arrival"].where(inside["arrived"]).tolist()
    assert np.allclose(t_listed, t_rows, rtol=1e-5, equal_nan=True)
    assert png_size(screenshot(browser, tmp_path, "campaign")) == (WIDTH, HEIGHT)


@BROWSER
@pytest.mark.slow
def test_a_cell_beyond_the_listing_cap_lists_its_lowest_indices_and_says_so(browser, campaign_folder, tmp_path,
                                                                             monkeypatch):
    """With LIST_MAX = 1 the fullest cell lists one run, the one of lowest index, and its caption gives
    the cell's count and where the other runs are."""
    from auvpolar import html
    from auvpolar.html import campaign as page
    out = tmp_path / "capped"
    shutil.copytree(campaign_folder, out)
    monkeypatch.setattr(page, "LIST_MAX", 1)
    html.write_campaign(out)
    urls, errors = load(browser, out / "report.html")
    assert errors == [], errors
    rows, ex, ey, counts = cell_counts(out, "cartesian", "ideal")
    i, j = np.unravel_index(np.argmax(counts), counts.shape)
    click_cell(browser, ex, ey, i, j)
    listed = browser.execute_script(
        "return [...document.querySelectorAll('#cell-runs tbody tr')].map((r) => r.cells[0].textContent)")
    caption = browser.execute_script("return document.getElementById('cell-runs-caption').textContent")
    inside = rows[(rows["e0"] >= ex[i]) & (rows["e0"] < ex[i + 1]) & (rows["theta0"] >= ey[j])
                  & (rows["theta0"] < ey[j + 1])]
    assert listed == [str(int(inside["index"].min()))]
    assert caption.endswith(f": {int(counts[i, j])} runs, the 1 of lowest index listed (every run is in the "
                            "folder's chunks/*.parquet)"), caption


# ---- make certify's runtime side: the certified set over its campaigns

def certificates(c_star=61 / 128):
    """A certificates.json with one certified level, as derivations/certify.py writes it (the record
    test_certify.py builds too): starts at rest, heading 0, V = x^2 (1 + m_u k1^2)/2 + y^2 (1 + m_v k1^2)/2."""
    from auvpolar import scenario
    scn = scenario.load(ROOT / "scenarios" / "campaign-section4.toml")
    m_u, m_v, k1 = scn.params["m_u"], scn.params["m_v"], scn.gains["k1"]
    axes = {"x": math.sqrt(2 * c_star / (1 + m_u * k1**2)), "y": math.sqrt(2 * c_star / (1 + m_v * k1**2))}
    return {"scenario": "scenarios/campaign-section4.toml", "solver": "z3", "version": "test", "timeout_seconds": 30.0,
            "limits": ["20", "20", "5"],
            "obligations": [{"id": "roa-saturation-cartesian", "law": "cartesian", "c_star": str(c_star),
                             "verdict": "holds", "seconds": 1.0, "limits": ["20", "20", "5"],
                             "forces": ["tau_u", "tau_v", "tau_r"], "units": ["N", "N", "N m"],
                             "initial_set": {"semi_axes": axes, "positions": ["x", "y"],
                                             "set": f"x^2 (1 + m_u k1^2)/2 + y^2 (1 + m_v k1^2)/2 <= {c_star}"}}]}


@BROWSER
@pytest.mark.slow
def test_certify_draws_its_campaigns_starts_and_the_certified_set(browser, tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    import pandas as pd

    from auvpolar import certified
    monkeypatch.chdir(ROOT)                       # the record's scenario path is the repository's
    out = tmp_path / "out"
    out.mkdir()
    (out / "certificates.json").write_text(json.dumps(certificates()))
    assert certified.main(["--out", str(out), "--samples", "16"]) == 0
    assert manifest.read(out)["certify"]["files"] == ["certified_set.png", "report.html"]
    urls, errors = load(browser, out / "report.html")
    assert all(u.startswith(("file:", "data:")) for u in urls) and errors == [], (urls, errors)
    # every start of the two campaigns is a marker of the figure, at its (x0, y0)
    rows = pd.concat([pd.read_parquet(out / folder / "chunks") for folder in certified.CAMPAIGNS])
    shown = browser.execute_script(
        "return document.getElementById('fig-certified').data.filter((d) => d.mode === 'markers')"
        ".flatMap((d) => d.x.map((x, i) => [x, d.y[i]]))")
    assert np.allclose(sorted(map(tuple, shown)), sorted(zip(rows["x0"], rows["y0"], strict=True)), rtol=1e-12)
    assert browser.execute_script("return document.querySelectorAll('#fig-certified .point').length") == len(rows)
    # each campaign's own page draws the certified set (certificates.json is in the folder above) over its map
    near = out / next(iter(certified.CAMPAIGNS)) / "report.html"
    urls, errors = load(browser, near)
    assert errors == [], errors
    names = browser.execute_script("return document.getElementById('fig-success-map').data.map((d) => d.name || '')")
    assert any(n.startswith("certified set: V <= c* = ") for n in names), names
