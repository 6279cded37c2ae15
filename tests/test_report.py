"""The HTML report (analysis.report.writer): self-contained, every section shown, rendered by Chromium.

The Chromium part needs Debian's `chromium` (apt-get install -y chromium); it is skipped, with
that reason, only where the binary is absent. It renders a test copy of the report with a small
script appended (the report itself has none) that records, after load, which sections have a
height on the page and how many images failed to decode; --dump-dom returns that record.
"""
from __future__ import annotations

import base64
import html
import io
import json
import re
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import pytest

from analysis.calibration.workflow import calibrate
from analysis.study import study_evaluator
from analysis.cli import main
from analysis.report.writer import ADAPTIVE_SECTIONS, CALIBRATION_SECTIONS, REPRODUCE_SECTIONS
from seedcal.errors import InputError

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
          "--disable-background-networking", "--disable-component-update", "--disable-sync",
          "--enable-logging=stderr", "--v=0"]
_PROBE = """<script>window.addEventListener('load', () => {
  const bad = [...document.images].filter(i => !i.complete || i.naturalWidth === 0).length;
  const shown = [...document.querySelectorAll('section')].filter(s => s.offsetHeight > 40).map(s => s.id);
  document.body.setAttribute('data-bad-images', String(bad));
  document.body.setAttribute('data-images', String(document.images.length));
  document.body.setAttribute('data-shown', shown.join(','));
});</script></body>"""


class _Sections(HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids, self.imgs, self.scripts, self.links = [], [], 0, []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "section":
            self.ids.append(a.get("id"))
        elif tag == "img":
            self.imgs.append(a.get("src", ""))
        elif tag == "script":
            self.scripts += 1
        for k in ("src", "href"):
            if k in a and re.match(r"^(https?:)?//", a[k] or ""):
                self.links.append(a[k])


def _check_self_contained(text: str, sections: dict) -> _Sections:
    from PIL import Image
    p = _Sections()
    p.feed(text)
    assert p.ids == list(sections), "every section, in order"
    assert p.scripts == 0 and not p.links, "no scripts, nothing fetched from the network"
    assert p.imgs, "figures embedded"
    for src in p.imgs:
        assert src.startswith("data:image/png;base64,")
        im = Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1])))
        assert im.format == "PNG" and im.size[0] > 100 and im.size[1] > 100
    assert "not drawn (" not in text, "a figure failed"
    return p


@pytest.fixture(scope="module")
def calibration_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("rep") / "cal"
    calibrate(d, study_evaluator(), report=True)
    return d


def test_calibration_report_self_contained(calibration_dir):
    text = (calibration_dir / "report.html").read_text(encoding="utf-8")
    p = _check_self_contained(text, CALIBRATION_SECTIONS)
    # figures: sweeps, diagnostics, perturbation, contour, 3-D, validation
    assert len(p.imgs) >= 6
    for needle in ("the study's own fitted response surface, not a DEM", "Parameters calibrated on a simplified "
                   "model belong to that model", "Identifiability: not identifiable", "relative error",
                   "Lack of Fit", "Coded:", "Actual:", "seedcal_version", "data/target_angle (provenance note)"):
        assert needle in html.unescape(text), needle


def test_report_command(calibration_dir, tmp_path, capsys):
    out = tmp_path / "again.html"
    assert main(["report", str(calibration_dir), "--out", str(out)]) == 0
    assert out.is_file() and "wrote" in capsys.readouterr().out
    _check_self_contained(out.read_text(encoding="utf-8"), CALIBRATION_SECTIONS)
    for argv in ([str(tmp_path / "nope")], [str(tmp_path)], [str(calibration_dir), "--out", str(tmp_path / "x" / "r.html")]):
        assert main(["report", *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("seedcal report: ")


def test_reproduce_report(tmp_path, capsys):
    # `seedcal report` on a `seedcal reproduce --out` folder recomputes it from seedcal.data
    (tmp_path / "reproduce.json").write_text('{"target": {"target_sd": null}}')
    assert main(["report", str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    text = Path(out["report"]).read_text(encoding="utf-8")
    _check_self_contained(text, REPRODUCE_SECTIONS)
    assert "Reconciliation: Table 9 run 5" in html.unescape(text)


def _chromium(args, timeout=120):
    with tempfile.TemporaryDirectory() as prof:
        return subprocess.run([CHROMIUM, *_FLAGS, f"--user-data-dir={prof}", *args], capture_output=True, text=True,
                              timeout=timeout)


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (apt-get install -y chromium)")
def test_chromium_renders_every_section(calibration_dir, tmp_path):
    text = (calibration_dir / "report.html").read_text(encoding="utf-8")
    probe = tmp_path / "probe.html"
    probe.write_text(text.replace("</body>", _PROBE, 1), encoding="utf-8")
    r = _chromium(["--virtual-time-budget=20000", "--dump-dom", probe.as_uri()])
    assert r.returncode == 0, r.stderr[-2000:]
    body = re.search(r"<body([^>]*)>", r.stdout).group(1)
    attrs = dict(re.findall(r'data-([a-z-]+)="([^"]*)"', body))
    assert attrs.get("bad-images") == "0", attrs
    assert int(attrs["images"]) >= 6
    assert attrs["shown"].split(",") == list(CALIBRATION_SECTIONS)
    assert "CONSOLE" not in r.stderr, "no console errors or messages from the page"
    shot = tmp_path / "shot.png"
    r = _chromium(["--window-size=1280,2400", f"--screenshot={shot}", (calibration_dir / "report.html").as_uri()])
    assert r.returncode == 0 and shot.is_file()
    from PIL import Image, ImageStat
    im = Image.open(shot).convert("L")
    assert im.size == (1280, 2400) and ImageStat.Stat(im).stddev[0] > 20, "the page is not blank"
    keep = Path(tempfile.gettempdir()) / "seedcal_report_screenshot.png"
    shutil.copyfile(shot, keep)  # for a person to look at


class _DrumLike:
    """The study's surface dressed as a DEM evaluator: a run folder with an angle series (with
    dem_core's '#' provenance lines) and end snapshot, and a slipping flag, as DrumEvaluator."""

    uses_run_dir = True
    responses = ("angle_deg", "slipping")

    def __init__(self):
        self.inner = study_evaluator(noise=False)
        self.parameters, self.factors = self.inner.parameters, self.inner.factors
        self.spec, self.config = "drumlike", {"evaluator": "drumlike", **self.inner.config}

    def __call__(self, params, seed, run_dir=None):
        import matplotlib.pyplot as plt
        import numpy as np
        y = self.inner(params, seed)["angle_deg"]
        d = Path(run_dir)
        t = np.linspace(0.2, 1.0, 9)
        (d / "angle_series.csv").write_text("# seedcal_version = x\nt_s,angle_deg,n_fit\n"
                                            + "".join(f"{a},{y + np.sin(a)},30\n" for a in t))
        fig, ax = plt.subplots(figsize=(2, 2))
        fig.savefig(d / "snapshot_end.png")
        plt.close(fig)
        # the fields of a DEM result.json the regime map reads (a 30 % bulk bed on 304 at 0.32)
        (d / "result.json").write_text(json.dumps({
            "params": {"preset": "drumlike", "drum": {"wall": "304"},
                       "interactions": {"pairs": {"seed-304": {"static_friction": 0.32}}}},
            "bed": {"fill_ratio": 0.30}, "regime": "slipping", "angle_deg": y}))
        return {"angle_deg": y, "slipping": 1.0}


def test_drum_files_and_slipping_in_the_report(tmp_path):
    res = calibrate(tmp_path / "c", _DrumLike(), validation_repeats=3, allow_slipping=True)
    text = html.unescape((tmp_path / "c" / "report.html").read_text(encoding="utf-8"))
    p = _check_self_contained(text, CALIBRATION_SECTIONS)
    drum = text[text.index('<section id="drum">'):text.index('<section id="provenance">')]
    # the regime map, the three validation runs' end snapshots and their angle series
    assert drum.count("<img") == 1 + 3 + 1
    n_runs = len(res.screening) + len(res.design) + len(res.validation)
    assert f"{n_runs} DEM runs at their settled bulk fill and seed-wall friction, {n_runs} slipping" in drum
    assert "3_validation/runs/run-00001/snapshot_end.png" in drum
    assert "3 of 3 validation runs SLIPPED" in text and "stage design: 17 of 17 runs SLIPPED" in text
    assert len(p.imgs) >= 10 and res.validation["slipping"].tolist() == [1.0, 1.0, 1.0]


def test_wall_and_joint_sections_when_present(calibration_dir, tmp_path):
    """The 4.3.6 and joint stages get their sections (before Provenance) once they were run."""
    import pandas as pd

    from analysis.calibration.joint import calibrate_joint
    from analysis.report.writer import STAGE_SECTIONS
    from analysis.report_folder import report_directory
    from analysis.evaluators.synthetic import SyntheticDrumEvaluator
    from analysis.calibration.wall_rolling import calibrate_wall_rolling
    d = tmp_path / "cal"
    shutil.copytree(calibration_dir, d)
    ev = SyntheticDrumEvaluator()
    calibrate_wall_rolling(d / "4_walls", ev, calibration=d, angles={"Q235": 35.5, "ABS": 33.0})
    cond = pd.DataFrame({"speed_rpm": [5.0, 15.0], "wall": ["304", "304"], "fill_percent": [30.0, 30.0],
                         "angle_deg": [31.9, 36.4]})
    calibrate_joint(d / "5_joint", ev, cond, fixed={"E": 0.012})
    text = report_directory(d).read_text(encoding="utf-8")
    order = list(CALIBRATION_SECTIONS)
    order[-1:-1] = list(STAGE_SECTIONS)
    _check_self_contained(text, dict.fromkeys(order))
    plain = html.unescape(text)
    walls = plain[plain.index('<section id="walls">'):plain.index('<section id="joint">')]
    # the study's published results beside seedcal's (data/calibrated_parameters.toml: 0.011, 0.010)
    assert "Q235" in walls and "ABS" in walls and "0.011" in walls and walls.count("<img") == 1
    assert "the calibration in" in walls   # the seed-seed set held came from this calibration folder
    joint = plain[plain.index('<section id="joint">'):plain.index('<section id="provenance">')]
    assert "Identifiability: identifiable" in joint and joint.count("<img") == 1
    if CHROMIUM is not None:   # rendered: the new sections have a height, their figures decode
        probe = tmp_path / "probe.html"
        probe.write_text(text.replace("</body>", _PROBE, 1), encoding="utf-8")
        r = _chromium(["--virtual-time-budget=20000", "--dump-dom", probe.as_uri()])
        attrs = dict(re.findall(r'data-([a-z-]+)="([^"]*)"', re.search(r"<body([^>]*)>", r.stdout).group(1)))
        assert attrs.get("bad-images") == "0" and attrs["shown"].split(",") == order, attrs


# -- an adaptive design fitted by a Gaussian process (issue 7) ---------------------------------
@pytest.fixture(scope="module")
def adaptive_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("rep") / "adaptive"
    res = calibrate(d, study_evaluator(), design="adaptive", adaptive={"budget": 11, "n_restarts": 1,
                                                                       "n_candidates": 256})
    return d, res


def _rendered(path: Path, tmp_path: Path) -> tuple[dict, str]:
    probe = tmp_path / "probe.html"
    probe.write_text(path.read_text(encoding="utf-8").replace("</body>", _PROBE, 1), encoding="utf-8")
    r = _chromium(["--virtual-time-budget=20000", "--dump-dom", probe.as_uri()])
    assert r.returncode == 0, r.stderr[-2000:]
    return dict(re.findall(r'data-([a-z-]+)="([^"]*)"', re.search(r"<body([^>]*)>", r.stdout).group(1))), r.stderr


def test_adaptive_calibration_report(adaptive_dir, tmp_path, capsys):
    """calibrate(design="adaptive") writes the GP's report: its own sections (no ANOVA), the
    numbers those of the calibration; `seedcal report DIR` rebuilds it; Chromium renders it."""
    from analysis.stats.cross_validation import cross_validate
    d, res = adaptive_dir
    assert res.report == str(d / "report.html")
    assert not any("report.html is not written" in n for n in res.notes)
    text = (d / "report.html").read_text(encoding="utf-8")
    p = _check_self_contained(text, ADAPTIVE_SECTIONS)
    # sweeps, band fraction, runs in the plane, GP diagnostics, contour and its zoom, validation
    assert len(p.imgs) >= 6
    plain = html.unescape(text)
    sec = {k: plain[plain.index(f'<section id="{k}">'):] for k in ADAPTIVE_SECTIONS}
    for needle in ("the study's own fitted response surface, not a DEM", "Parameters calibrated on a simplified "
                   "model belong to that model", "No ANOVA", "Identifiability: not identifiable", "relative error",
                   "seedcal_version", "data/target_angle (provenance note)", "Shaded: the credible band"):
        assert needle in plain, needle
    assert "Lack of Fit" not in plain and "Coded:" not in plain   # the quadratic's sections are not there
    # the adaptive section shows the design's own history: every batch's band fraction as recorded
    hist = res.stages["design"]["adaptive"]["history"]
    assert len(hist) == 11 - 7 + 1   # the 7-run Latin hypercube (2 d + 3), then one run per batch
    adaptive = sec["adaptive"][:sec["adaptive"].index('<section id="surrogate">')]
    for h in hist:
        assert f"<td>{h['band_fraction']:.4g}</td>" in adaptive
    # the surrogate section: the fit's kernel and the leave-one-out comparison, recomputed here
    fit = res.fit
    surr = sec["surrogate"][:sec["surrogate"].index('<section id="inversion">')]
    assert f"<td>{fit.log_marginal_likelihood:.5g}</td>" in surr
    for name, ls in fit.length_scales.items():
        assert f"<td class='t'>{name}</td><td>{ls:.5g}</td>" in surr
    cv = cross_validate(res.design, "angle_deg", list(fit.factors), gp_options={"kernel": "matern52",
                                                                                "n_restarts": 1})
    for model in ("quadratic", "reduced", "gp"):
        assert f"<td>{cv.metric(model, 'rmse'):.4g}</td>" in surr and f"<td>{cv.metric(model, 'pred_r2'):.4g}</td>" in surr
    # `seedcal report DIR` rebuilds the same sections from the stores (evaluating nothing)
    out = tmp_path / "again.html"
    assert main(["report", str(d), "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["report"] == str(out)
    again = _check_self_contained(out.read_text(encoding="utf-8"), ADAPTIVE_SECTIONS)
    assert len(again.imgs) == len(p.imgs)
    if CHROMIUM is None:
        pytest.skip("Debian's chromium is not installed (apt-get install -y chromium): not rendered")
    attrs, stderr = _rendered(d / "report.html", tmp_path)
    assert attrs.get("bad-images") == "0" and int(attrs["images"]) == len(p.imgs), attrs
    assert attrs["shown"].split(",") == list(ADAPTIVE_SECTIONS)
    assert "CONSOLE" not in stderr, "no console errors or messages from the page"


def test_standardised_loo_residuals_are_those_of_the_gp_without_each_run(adaptive_dir):
    """The report's standardised LOO residuals divide by `GaussianProcessFit.loo_sd`, the closed form
    1 / sqrt([K^-1]_ii) of Rasmussen & Williams eq. 5.12. Reference: the predictive sd of run i
    from the GP conditioned on the other runs, K_ii - k_i' K_-i^-1 k_i, with the same kernel
    (scikit-learn's Matern, nu 5/2, at the fitted length scales) built here."""
    import numpy as np
    from sklearn.gaussian_process.kernels import Matern
    fit = adaptive_dir[1].fit
    Z = fit.coded[[f.name for f in fit.factors]].to_numpy(dtype=float)
    K = fit.signal_variance * Matern(length_scale=list(fit.length_scales.values()), nu=2.5)(Z)
    K += fit.noise_variance * np.eye(len(Z))
    ref = []
    for i in range(len(Z)):
        o = np.arange(len(Z)) != i
        ref.append(np.sqrt(K[i, i] - K[i, o] @ np.linalg.solve(K[np.ix_(o, o)], K[o, i])))
    np.testing.assert_allclose(fit.loo_sd, ref, rtol=1e-6)


class _SlippingDrum(_DrumLike):
    """A drum whose every bed slips, with the slip criterion of the study's baseline."""

    def slip_criterion(self, target=None):
        from dem_core.slip import slip_criterion
        return slip_criterion(0.30, 0.32, 38.6 if target is None else target)


def test_a_screening_that_slips_stops_with_advice_unless_allowed(tmp_path):
    with pytest.raises(InputError, match=r"screening: (\d+) of \1 beds SLIPPED.*bulk fill of at least 0\.40"):
        calibrate(tmp_path / "c", _SlippingDrum(), validation_repeats=3)
    assert (tmp_path / "c" / "1_screening").is_dir()          # the screening runs are kept
    assert not (tmp_path / "c" / "2_design").exists()
    res = calibrate(tmp_path / "c", _SlippingDrum(), validation_repeats=3, allow_slipping=True)
    from analysis.report.writer import calibration_answer
    n = len(res.screening) + len(res.validation)     # (the design's flags are kept beside it)
    assert calibration_answer(res)["regime"]["slipped"] >= n
    assert res.fidelity["slip_criterion"]["flows"] is False
    head = res.summary().split("Screening")[0]
    assert "SLIPPED" in head and "slip criterion" in head


def test_report_and_summary_open_with_the_answer(calibration_dir):
    """Issue 29: the report's first section is the answer (parameters with uncertainty,
    reachable, regime, validation error, adequacy in words); the text summary opens with it too."""
    from analysis.report.writer import calibration_answer
    text = (calibration_dir / "report.html").read_text()
    p = _Sections()
    p.feed(text)
    assert p.ids[0] == "summary"
    body = text[text.index('<section id="summary"'):text.index('<section id="fidelity"')]
    res = calibrate(calibration_dir, study_evaluator(), report=False, resume_only=True)  # evaluates nothing
    a = calibration_answer(res)
    for prm in a["parameters"]:
        assert f"<td class='t'>{prm['name']}</td>" in body
    assert "Validation error against the target" in body and "Design-Expert" in body
    assert "Regime of the runs" in body
    v = res.validation_summary
    assert a["validation"]["relative_error_percent"] == v["relative_error_percent"]
    lines = res.summary().splitlines()
    assert lines[1] == "Answer:" and any(line.startswith("  model: ") for line in lines[2:12])
