"""Output files of the CLI are checked before any work, and results are printed first.

``vibrogym run --plot``, ``vibrogym bench --markdown/--chart`` and ``vibrogym sweep --out``:
a missing parent directory, a directory, an unwritable place or (for pictures) a suffix
other than .png/.svg/.pdf exits 2 with an ``error:`` line before anything is simulated
(the simulation, the benchmark and the sweep are replaced by stand-ins that fail the test
if called).  A plot that fails after the run exits 4 with an error line, the V_m already
printed.  In-process (``cli.main``), so no subprocess start-up.
"""
import json
import math
import os


import vibrogym.picture as picture
import vibrogym.simulation as vsim
from vibrogym import cli
from vibrogym.studies import bench as B
from vibrogym.studies import sweep as S

RUN = ["run", "--scene", "single", "--amplitude", "1e-4", "--angle", "30", "--duration", "0.1",
       "--settle", "0.05"]
SWEEP = ["sweep", "--scene", "periodic", "--set", "n_particles=8", "--settle", "0.02",
         "--duration", "0.05", "--workers", "0", "--no-progress"]


def boom(*_a, **_k):
    raise AssertionError("the work started before the output path was checked")


def unwritable_dir(tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o500)
    try:
        (d / "probe").touch()
    except OSError:
        return d
    (d / "probe").unlink()
    return None                               # root ignores permission bits


def bad_paths(tmp_path, name):
    """(path, word the error names) for each way an output path can be bad."""
    (tmp_path / "adir.png").mkdir()
    (tmp_path / "afile").write_text("x")
    out = [(tmp_path / "missing" / name, "does not exist"),
           (tmp_path / "adir.png", "not a directory"),
           (tmp_path / "afile" / name, "is not a directory")]
    ro = unwritable_dir(tmp_path)
    if ro is not None:
        out.append((ro / name, "writable"))
    return out


def run_main(capsys, argv):
    code = cli.main([str(a) for a in argv])
    got = capsys.readouterr()
    return code, got.out, got.err


def test_run_bad_plot_path_exits_2_before_simulating(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(vsim, "Simulation", boom)
    cases = bad_paths(tmp_path, "f.png") + [(tmp_path / "f.jpg", ".png, .svg, .pdf"),
                                         (tmp_path / "flow", ".png, .svg, .pdf")]
    for path, word in cases:
        code, out, err = run_main(capsys, [*RUN, "--plot", path])
        assert code == 2 and out == "", (path, err)
        assert err.startswith("error: --plot") and word in err, (path, err)


def test_bench_bad_markdown_or_chart_exits_2_before_benchmarking(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(B, "run_benchmark", boom)
    for path, word in bad_paths(tmp_path, "table.md"):
        code, out, err = run_main(capsys, ["bench", "--quick", "--markdown", path])
        assert code == 2 and out == "" and err.startswith("error: --markdown"), (path, err)
        assert word in err
    code, _out, err = run_main(capsys, ["bench", "--quick", "--chart", tmp_path / "c.gif"])
    assert code == 2 and err.startswith("error: --chart") and ".png" in err


def test_sweep_bad_out_exits_2_before_running(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(S, "run_point", boom)
    for path, word in bad_paths(tmp_path, "s.csv"):
        code, out, err = run_main(capsys, [*SWEEP, "--out", path])
        assert code == 2 and out == "" and err.startswith("error: --out"), (path, err)
        assert word in err
    assert not (tmp_path / "missing").exists()


def test_existing_output_files_are_left_as_they_are_by_the_check(tmp_path):
    f = tmp_path / "keep.png"
    f.write_bytes(b"old")
    before = f.stat().st_mtime_ns
    assert cli.check_output("--plot", f, cli.PLOT_SUFFIXES) == f
    assert f.read_bytes() == b"old" and f.stat().st_mtime_ns == before
    assert cli.check_output("--plot", tmp_path / "new.SVG", cli.PLOT_SUFFIXES)
    assert os.listdir(tmp_path) == ["keep.png"]                  # the probe is removed


def test_failed_plot_still_prints_v_m_and_exits_nonzero(tmp_path, monkeypatch, capsys):
    def disk_full(*_a, **_k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(picture, "save_flow_pattern", disk_full)
    code, out, err = run_main(capsys, [*RUN, "--json", "--plot", tmp_path / "f.png"])
    assert code == cli.EXIT_OUTPUT == 4
    report = json.loads(out)
    assert math.isfinite(report["conveying_velocity"])
    assert "error: could not write --plot" in err and "No space left" in err


def test_plot_formats_are_written(tmp_path, capsys):
    code, out, err = run_main(capsys, [*RUN, "--plot", tmp_path / "f.svg"])
    assert code == 0, err
    assert "V_m" in out and (tmp_path / "f.svg").read_text().lstrip().startswith("<?xml")


def test_failed_bench_chart_still_prints_the_table(tmp_path, monkeypatch, capsys):
    fake = {"machine": {"cpu": "cpu", "cores": 1, "numba": "0", "numpy": "0", "python": "3"},
            "single": [], "batch": []}
    monkeypatch.setattr(B, "run_benchmark", lambda **_k: fake)
    monkeypatch.setattr(B, "plot_chart", lambda *_a: (_ for _ in ()).throw(RuntimeError("x")))
    md = tmp_path / "t.md"
    code, out, err = run_main(capsys, ["bench", "--quick", "--markdown", md,
                                       "--chart", tmp_path / "c.png"])
    assert code == 4 and out.startswith("Machine: cpu") and "could not write --chart" in err
    assert md.read_text() == out.rstrip("\n") + "\n"
