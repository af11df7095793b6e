"""Issue 23, hostile and careless input round 3: the shared bounded reader, CSVs parsed into
arrays, ownership of outputs, output folders, a read-only install, the environment switch,
threads and strided arrays.

Each test fails on the code before the issue (a FIFO or /dev/zero read whole or waited on, a
48 MB CSV built as Python lists, a phrase anywhere in a file taken as our marker, a folder of
the user's notes refused, numba's cache failing the import, ``HYBRID_PIN_COMPILED=off`` keeping
it on, two threads sharing one ReducedDynamics silently, a strided u re-compiling a kernel).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from _budget import hostile_budget

import hybrid_pin
from hybrid_pin import cli, examples
from hybrid_pin._files import MANIFEST, has_marker, png_with_marker, write_text
from hybrid_pin._reading import MAX_JSON_DEPTH, read_bounded, read_json_file
from hybrid_pin._tables import MAX_CSV_BYTES, read_columns, read_table
from hybrid_pin.exceptions import (
    ConcurrentUseError,
    InputLimitError,
    OutputFileError,
    SpecError,
)
from hybrid_pin.kernels import compiled

REPO = Path(__file__).resolve().parent.parent
FORGING_YAML = REPO / "robots" / "forging" / "forging.yaml"
FORGING_URDF = REPO / "robots" / "forging" / "forging.urdf"


@contextlib.contextmanager
def wall_guard(seconds: float = 60.0) -> Iterator[None]:
    """Fail instead of hanging when a read blocks (the bug these tests catch)."""

    def on_alarm(signum, frame):
        raise TimeoutError(f"blocked for more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def run(argv: list[str], capsys) -> tuple[int, str]:
    code = cli.main(argv)
    return code, capsys.readouterr().err


# ------------------------------------------------------------------ the one bounded reader
@pytest.mark.parametrize("kind", ["fifo", "dev_zero_link", "directory"])
def test_the_reader_refuses_what_is_not_a_regular_file_without_blocking(tmp_path, kind):
    path = tmp_path / "input.urdf"
    if kind == "fifo":
        os.mkfifo(path)
        word = "a pipe"
    elif kind == "dev_zero_link":
        path.symlink_to("/dev/zero")
        word = "a device"
    else:
        path.mkdir()
        word = "a directory"
    with hostile_budget(), pytest.raises(SpecError, match=word) as info:
        read_bounded(path, limit=MAX_CSV_BYTES, field="--thing", what="URDF")
    assert info.value.field == "--thing"


def test_the_reader_stops_at_the_limit(tmp_path):
    path = tmp_path / "big.csv"
    path.write_bytes(b"1" * 1001)
    assert read_bounded(path, limit=1001, field="f") == b"1" * 1001
    with pytest.raises(InputLimitError) as info:
        read_bounded(path, limit=1000, field="f")
    assert info.value.limit == 1000


@pytest.mark.parametrize("depth", [MAX_JSON_DEPTH + 1, 200_000])
def test_nested_json_is_a_typed_error_not_a_recursion_error(tmp_path, depth):
    path = tmp_path / "_study.json"
    path.write_text("[" * depth + "]" * depth)
    with hostile_budget(), pytest.raises(InputLimitError, match="levels of JSON nesting"):
        read_json_file(path, field="results")
    # nesting within the bound, and brackets inside strings, parse as JSON
    path.write_text('{"a": [[["' + "[" * 100 + '\\"["]]]}')
    assert read_json_file(path, field="results") == {"a": [[["[" * 100 + '"[']]]}


@pytest.mark.parametrize("kind", ["nested", "fifo", "dev_zero_link"])
def test_a_hostile_manifest_does_not_break_out_commands(tmp_path, capsys, kind):
    """``DIR/.hybrid_pin_outputs.json`` nested 200,000 deep, a FIFO or /dev/zero: the command
    still runs (the manifest is ignored: nothing in the folder counts as ours) and a file of the
    user's under an output's name stays untouched."""
    out = tmp_path / "out"
    out.mkdir()
    manifest = out / MANIFEST
    if kind == "nested":
        manifest.write_text("[" * 200_000 + "]" * 200_000)
    elif kind == "fifo":
        os.mkfifo(manifest)
    else:
        manifest.symlink_to("/dev/zero")
    (out / "simulation.csv").write_text("t,mine\n0,1\n")
    argv = ["simulate", str(FORGING_YAML), "--tau", "0,0,0,0", "--t-end", "0.004", "--dt",
            "0.002", "--out", str(out), "-q"]
    with wall_guard():
        code, err = run(argv, capsys)
    assert code == 2 and "simulation.csv" in err and "not written by hybrid_pin" in err, err
    assert (out / "simulation.csv").read_text() == "t,mine\n0,1\n"
    (out / "simulation.csv").unlink()
    with wall_guard():
        code, err = run(argv, capsys)
    if kind == "dev_zero_link":  # a symlink where the manifest goes: never written through
        assert code == 2 and MANIFEST in err and "symbolic link" in err, err
        assert manifest.is_symlink() and not (out / "simulation.csv").exists()
    else:
        assert code == 0, err


# ------------------------------------------------------------------ CSVs into float arrays
def _big_csv(path: Path, target_bytes: int) -> tuple[int, np.ndarray]:
    """A trajectory CSV of about ``target_bytes``: t and four columns of 17-digit floats, the
    rows repeating one block (the values are known to the test: row k has t = k)."""
    block_rows = 1000
    vals = np.array([0.12345678901234567, -1.2345678901234567, 2.3456789012345678e-3,
                     -3.4567890123456789])
    tail = ",".join(repr(float(v)) for v in vals)
    row_len = len(f"{10**6},{tail}\n")
    n_rows = target_bytes // row_len
    with path.open("wb") as fh:
        fh.write(b"t,q1,q12,q22,q4\n")
        for start in range(0, n_rows, block_rows):
            stop = min(n_rows, start + block_rows)
            fh.write("".join(f"{k},{tail}\n" for k in range(start, stop)).encode())
    return n_rows, vals


def test_a_48_mb_csv_is_parsed_into_arrays_within_the_budget(tmp_path):
    """48 MB (under the 64 MB limit): parsed straight into float arrays within 500 MB and 5 s
    (the old reader built Python lists: 1.5-2.6 GB, MemoryError)."""
    path = tmp_path / "traj.csv"
    n_rows, vals = _big_csv(path, 48 * 2**20)
    assert 400_000 < n_rows < 1_000_000
    with hostile_budget():
        cols = read_columns(path, "--trajectory", ["t", "q1", "q12", "q22", "q4"])
    assert cols["t"].shape == (n_rows,) and cols["t"][-1] == n_rows - 1
    for name, v in zip(["q1", "q12", "q22", "q4"], vals):
        assert cols[name][0] == v and cols[name][-1] == v  # round trip of repr(): exact


def test_the_sample_limit_refuses_before_parsing(tmp_path):
    path = tmp_path / "traj.csv"
    n_rows, _ = _big_csv(path, 2 * 2**20)
    with hostile_budget(), pytest.raises(InputLimitError, match="rows") as info:
        read_table(path, "--poses", max_rows=1000)
    assert info.value.limit == 1000
    assert read_table(path, "--poses", max_rows=n_rows)[1].shape == (n_rows, 5)


def test_csv_values_errors_name_the_field_and_row(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,q1\n0,1\n1,x\n")
    with pytest.raises(SpecError, match=r"--tau values.*numbers, 2 per row.*line 3, column 2: 'x'"):
        read_table(path, "--tau")
    path.write_text("\nt,q1\n0,1\n\n1\n")
    with pytest.raises(SpecError, match=r"--tau values.*line 5 has 1 values"):
        read_table(path, "--tau")
    path.write_text("t,q1\n0,1\n1,inf\n")
    with pytest.raises(SpecError, match=r"--tau row 2 column q1"):
        read_table(path, "--tau")
    path.write_text("t,q1\n")
    with pytest.raises(SpecError, match=r"at least one row"):
        read_table(path, "--tau")


def test_a_byte_order_mark_is_read(tmp_path):
    """Excel's "CSV UTF-8" starts with a BOM; so may a YAML description saved on Windows."""
    path = tmp_path / "excel.csv"
    path.write_bytes(b"\xef\xbb\xbft,q1\r\n0,1.5\r\n1,2.5\r\n")
    cols = read_columns(path, "--trajectory", ["t", "q1"])
    np.testing.assert_array_equal(cols["q1"], [1.5, 2.5])
    yaml_path = tmp_path / "arm.yaml"
    yaml_path.write_bytes(b"\xef\xbb\xbf" + FORGING_YAML.read_bytes())
    with_bom, plain = hybrid_pin.load_spec(yaml_path), hybrid_pin.load_spec(FORGING_YAML)
    assert (with_bom.links, with_bom.loops) == (plain.links, plain.loops)


# ------------------------------------------------------------------ ownership of an output
def test_the_marker_counts_only_in_the_header_position(tmp_path):
    """Our writers' files are ours; the phrase in a user's notes or in a copy of our README
    is not a marker."""
    spec = hybrid_pin.spec_from_dict(examples.single_loop_arm("A"))
    urdf, instance = hybrid_pin.write_urdf(spec, tmp_path / "a.urdf")
    png = tmp_path / "a.png"
    png.write_bytes(png_with_marker(_tiny_png()))
    notes = tmp_path / "notes.txt"
    notes.write_text("The URDF was generated by hybrid_pin last week.\n")
    readme = tmp_path / "README.md"
    shutil.copy(REPO / "README.md", readme)
    assert "generated by hybrid_pin" in readme.read_text().lower()
    xml_quote = tmp_path / "mine.xml"
    xml_quote.write_text("<robot>\n<!-- Generated by hybrid_pin, then edited by me -->\n")
    plain_png = tmp_path / "plain.png"
    plain_png.write_bytes(_tiny_png() + b"tEXtSoftware\x00Generated by hybrid_pin")
    assert has_marker(urdf) and has_marker(instance) and has_marker(png)
    for foreign in (notes, readme, xml_quote, plain_png):
        assert not has_marker(foreign), foreign


def _tiny_png() -> bytes:
    import struct
    import zlib

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    ihdr = struct.pack(">IIBBBBB", 1, 1, 8, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
            + chunk(b"IDAT", zlib.compress(b"\x00\x00")) + chunk(b"IEND", b""))


@pytest.mark.parametrize("name", ["notes.txt", "README.md"])
def test_export_mjcf_never_overwrites_a_file_that_only_quotes_the_marker(tmp_path, capsys, name):
    target = tmp_path / name
    if name == "README.md":
        shutil.copy(REPO / "README.md", target)
    else:
        target.write_text("Remember: the MJCF is generated by hybrid_pin.\n")
    before = target.read_bytes()
    code, err = run(["export-mjcf", str(FORGING_URDF), "-o", str(target)], capsys)
    assert code == 2 and "not written by hybrid_pin" in err, err
    assert target.read_bytes() == before
    # and a file it wrote is overwritten without --force
    ours = tmp_path / "forging.xml"
    assert run(["export-mjcf", str(FORGING_URDF), "-o", str(ours)], capsys)[0] == 0
    assert run(["export-mjcf", str(FORGING_URDF), "-o", str(ours)], capsys)[0] == 0


# ------------------------------------------------------------------ output folders
def test_a_symlinked_out_is_refused(tmp_path, capsys):
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    code, err = run(["simulate", str(FORGING_YAML), "--tau", "0,0,0,0", "--t-end", "0.004",
                     "--dt", "0.002", "--out", str(link), "-q"], capsys)
    assert code == 2 and "symbolic link" in err, err
    assert list(real.iterdir()) == []


def test_out_may_hold_the_users_files(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("keep me\n")
    (out / "scripts").mkdir()
    (out / "scripts" / "plot.py").write_text("print(1)\n")
    code, err = run(["simulate", str(FORGING_YAML), "--tau", "0,0,0,0", "--t-end", "0.004",
                     "--dt", "0.002", "--out", str(out), "-q"], capsys)
    assert code == 0, err
    assert (out / "notes.txt").read_text() == "keep me\n"
    assert (out / "scripts" / "plot.py").read_text() == "print(1)\n"
    assert (out / "simulation.csv").exists()


def test_a_manifest_entry_does_not_cover_an_edited_file(tmp_path):
    folder = tmp_path / "d"
    write_text(folder / "a.csv", "t\n0\n", manifest=True)
    write_text(folder / "a.csv", "t\n1\n", manifest=True)  # ours: listed with this hash
    (folder / "a.csv").write_text("t\n2, generated by hybrid_pin\n")
    with pytest.raises(OutputFileError, match="not written by hybrid_pin"):
        write_text(folder / "a.csv", "t\n3\n", manifest=True)


# ------------------------------------------------------------------ a read-only install
def test_a_read_only_install_starts_and_compiles_without_a_cache(tmp_path):
    """The package copied where numba can keep no cache: its ``__pycache__`` folders are
    files (so even root cannot create them) and HOME, XDG_CACHE_HOME point below a file.
    ``--help`` and a compiled call work; one INFO line says the cache is off."""
    copy = tmp_path / "site"
    shutil.copytree(REPO / "hybrid_pin", copy / "hybrid_pin",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for folder in [p for p in (copy / "hybrid_pin").rglob("*") if p.is_dir()] + [
            copy / "hybrid_pin"]:
        (folder / "__pycache__").write_text("not a folder\n")
    blocker = tmp_path / "blocker"
    blocker.write_text("a file, not a folder\n")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "HYBRID_PIN_"))}
    env.update(PYTHONPATH=str(copy), HOME=str(blocker / "home"),
               XDG_CACHE_HOME=str(blocker / "cache"), PYTHONDONTWRITEBYTECODE="1",
               MPLCONFIGDIR=str(tmp_path / "mpl"))
    help_run = subprocess.run([sys.executable, "-m", "hybrid_pin", "--help"], env=env,
                              cwd=tmp_path, capture_output=True, text=True, timeout=240)
    assert help_run.returncode == 0, help_run.stderr
    script = (
        "import logging, sys; logging.basicConfig(level=logging.INFO, stream=sys.stderr)\n"
        "import hybrid_pin\n"
        "assert hybrid_pin.__file__.startswith(sys.argv[1]), hybrid_pin.__file__\n"
        "from hybrid_pin.kernels import compiled_math as cm\n"
        "import numpy as np\n"
        "a = np.array([[2.0, 1.0], [1.0, 3.0]]); out = np.empty((2, 2))\n"
        "print(cm.NUMBA is not None)\n")
    res = subprocess.run([sys.executable, "-c", script, str(copy)], env=env, cwd=tmp_path,
                         capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stderr
    if res.stdout.strip() == "True":  # numba installed: it said so, once
        assert res.stderr.count("no writable cache folder") == 1, res.stderr


# ------------------------------------------------------------------ the environment switch
@pytest.mark.parametrize("text, on", [("0", False), ("off", False), ("False", False),
                                      (" no ", False), ("1", True), ("on", True),
                                      ("TRUE", True), ("yes", True), ("", True)])
def test_the_switch_reads_the_usual_spellings(text, on):
    assert compiled.switch_value(text) is on


@pytest.mark.parametrize("text", ["maybe", "disable", "2", "0ff"])
def test_an_odd_switch_value_is_refused(text, monkeypatch):
    with pytest.raises(SpecError, match="HYBRID_PIN_COMPILED") as info:
        compiled.switch_value(text)
    assert "'off'" in str(info.value)
    monkeypatch.setenv("HYBRID_PIN_COMPILED", text)
    try:
        with pytest.raises(SpecError, match="HYBRID_PIN_COMPILED"):
            compiled.reread_switch()
    finally:
        monkeypatch.delenv("HYBRID_PIN_COMPILED")
        compiled.reread_switch()


def test_off_switches_the_compiled_code_off(monkeypatch):
    monkeypatch.setenv("HYBRID_PIN_COMPILED", "off")
    try:
        assert compiled.reread_switch() is False
    finally:
        monkeypatch.delenv("HYBRID_PIN_COMPILED")
        compiled.reread_switch()


# ------------------------------------------------------------------ threads and strides
def test_a_second_thread_is_refused_while_a_call_runs(forging_robot):
    """Deterministic: inside a simulation's τ(t) callback (the dynamics busy), another thread
    calls inverse_dynamics and gets ConcurrentUseError; the same thread may call in again."""
    dyn = hybrid_pin.ReducedDynamics(forging_robot)
    u0 = np.array([0.5, 0.1, 0.15, 0.0])
    zero = np.zeros(4)
    seen: list[BaseException | None] = []

    def other_thread():
        try:
            dyn.inverse_dynamics(u0, zero, zero)
            seen.append(None)
        except BaseException as exc:  # noqa: BLE001 - recorded for the assertion
            seen.append(exc)

    def tau(t):
        if not seen:
            th = threading.Thread(target=other_thread)
            th.start()
            th.join()
        return np.zeros(4)

    dyn.simulate(u0, zero, tau, 0.004, 0.002)
    assert len(seen) == 1 and isinstance(seen[0], ConcurrentUseError), seen
    assert "ReducedDynamics.inverse_dynamics" in str(seen[0])
    # after the call, another thread may use it (in turn)
    th = threading.Thread(target=other_thread)
    th.start()
    th.join()
    assert seen[1] is None


def test_threads_sharing_one_dynamics_get_right_answers_or_the_error(forging_robot):
    """Two threads hammering one ReducedDynamics: every answer returned equals the one computed
    alone (to round-off, 1e-9 relative), the others are ConcurrentUseError (before the guard,
    about one in ten answers was silently wrong)."""
    dyn = hybrid_pin.ReducedDynamics(forging_robot)
    alone = hybrid_pin.ReducedDynamics(forging_robot.copy())
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 2.0, 150)
    U = np.column_stack([np.pi * t / 15, 0.1 + 0.01 * t, 0.15 + 0.01 * t, 0.0 * t])
    dU = np.tile([np.pi / 15, 0.01, 0.01, 0.0], (len(t), 1))
    ddU = rng.normal(scale=0.1, size=U.shape)
    ref = [alone.inverse_dynamics(U[k], dU[k], ddU[k]).tau_u for k in range(len(t))]
    wrong, refused = [], [0]

    def worker(order):
        for k in order:
            try:
                tau = dyn.inverse_dynamics(U[k], dU[k], ddU[k], check_limits=False).tau_u
            except ConcurrentUseError:
                refused[0] += 1
                continue
            if not np.allclose(tau, ref[k], rtol=1e-9, atol=1e-9 * np.abs(ref[k]).max()):
                wrong.append(k)

    threads = [threading.Thread(target=worker, args=(range(len(t)),)),
               threading.Thread(target=worker, args=(range(len(t) - 1, -1, -1),))]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert wrong == []


def test_a_strided_u_is_copied_not_compiled_again(forging_robot):
    """A strided (non-contiguous) u would make numba compile its kernel again for that layout
    (2-4 s once inside a control loop); it is copied instead: the kernel keeps one signature."""
    if not compiled.compiled_available():
        pytest.skip("the compiled kernel is off (numba not installed or switched off)")
    from hybrid_pin.kernels import compiled_calls

    dyn = hybrid_pin.ReducedDynamics(forging_robot)
    u = np.array([0.5, 0.1, 0.15, 0.0])
    zero = np.zeros(4)
    first = dyn.inverse_dynamics(u, zero, zero).tau_u
    before = len(compiled_calls.step.signatures)
    wide = np.zeros((4, 3))
    wide[:, 1] = u + 1e-4
    strided = wide[:, 1]
    assert not strided.flags.c_contiguous
    second = dyn.inverse_dynamics(strided, zero[::1], zero).tau_u
    assert len(compiled_calls.step.signatures) == before
    expected = hybrid_pin.ReducedDynamics(forging_robot.copy()).inverse_dynamics(
        np.ascontiguousarray(strided), zero, zero).tau_u
    np.testing.assert_allclose(second, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    assert not np.allclose(first, second)


def _compiled_signatures() -> int:
    """How many specialisations numba holds over every compiled kernel of the package."""
    from hybrid_pin.kernels import compiled_calls, compiled_math, compiled_terms

    return sum(len(obj.signatures) for mod in (compiled_calls, compiled_math, compiled_terms)
               for obj in vars(mod).values() if hasattr(obj, "signatures"))


def test_read_only_and_broadcast_inputs_are_copied_not_compiled_again(forging_robot):
    """A read-only array or a broadcast view is another numba type: copied, never compiled
    for (each first call took 4-5 s before); the answers equal those of plain arrays."""
    if not compiled.compiled_available():
        pytest.skip("the compiled kernel is off (numba not installed or switched off)")
    dyn = hybrid_pin.ReducedDynamics(forging_robot)
    u = np.array([0.5, 0.1, 0.15, 0.0])
    s = forging_robot.assemble(u)
    ds = forging_robot.velocity(s, np.array([0.1, 0.01, 0.0, 0.0]))
    tau = dyn.inverse_dynamics(u, np.zeros(4), np.zeros(4)).tau_u
    plain = dyn.forward_dynamics(s, ds, tau)
    dyn.inverse_dynamics(u, np.zeros(4), np.zeros(4))
    before = _compiled_signatures()
    ro_s, ro_ds = s.copy(), ds.copy()
    ro_s.flags.writeable = ro_ds.flags.writeable = False
    zero_b = np.broadcast_to(0.0, (4,))
    np.testing.assert_array_equal(dyn.forward_dynamics(ro_s, ro_ds, tau), plain)
    dyn.forward_dynamics(s, np.broadcast_to(0.0, ds.shape), tau)
    dyn.inverse_dynamics(u, zero_b, zero_b)
    ro_u = u.copy()
    ro_u.flags.writeable = False
    dyn.inverse_dynamics(ro_u, np.zeros(4), np.zeros(4))
    assert _compiled_signatures() == before


def test_an_odd_switch_value_stops_every_command(monkeypatch, capsys):
    """Found in review: ``HYBRID_PIN_COMPILED=maybe`` passed ``check`` (only commands that
    reached the compiled kernel refused it); now every command refuses it up front."""
    monkeypatch.setenv("HYBRID_PIN_COMPILED", "maybe")
    try:
        code, err = run(["check", str(FORGING_YAML)], capsys)
    finally:
        monkeypatch.delenv("HYBRID_PIN_COMPILED")
        compiled.reread_switch()
    assert code == 2 and "HYBRID_PIN_COMPILED" in err and err.count("\n") == 1, err
