"""Coverage-guided fuzzing (atheris, libFuzzer) of everything that reads untrusted bytes.

    python -m twr.fuzz TARGET --seconds N [--corpus DIR]

Targets and what each must never do:

``decoder``   the streaming decoder, every dialect, bytes in any chunking: raise, or return
              a message that does not re-encode to itself, or miscount (frames = Σ by_message).
``sent``      frames of real messages, then damage a noisy link does (up to 3 flipped bits a
              frame, a dropped byte in a binary frame, line noise between frames): return a
              message not sent.  A CRC-16 catches every error of up to 3 bits; a binary
              frame's fixed length catches every dropped byte; a dropped byte in a *text*
              line shifts the rest of it and passes the CRC-16 once in 65,536 (this target
              found such a line in a 10-minute run), so it is not part of this contract.
``batch``     the vectorised binary decoder against the streaming one on the same bytes:
              raise, or disagree.
``commands``  the virtual firmware's command input (either dialect) and the 10 ms of
              device time after it: raise.
``inputs``    the CSV and MCAP readers of ``twr calibrate`` and ``twr identify``: raise
              anything but :class:`twr.common.errors.UserError`.

Without atheris (``pip install atheris``) the same targets run on random mutations of the
seed inputs, so the checks still run, unguided.  The last line is one JSON object:
``{"target", "engine", "seconds", "executions", "executions_per_s"}``.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import sys
import tempfile
import time
from pathlib import Path

TARGETS = ("decoder", "sent", "batch", "commands", "inputs")
MAX_LEN = 4096


# what each target runs, imported under instrumentation (only that: instrumenting the
# whole toolkit costs seconds of start-up per run)
TARGET_MODULES = {"decoder": ("twr.link",), "sent": ("twr.link",), "batch": ("twr.link",),
                  "commands": ("twr.link", "twr.sim_devices.device"),
                  "inputs": ("twr.link", "twr.calibrate.inputs", "twr.identify.data")}


def _instrumented(target: str):
    """Import what ``target`` fuzzes under atheris' instrumentation (coverage and comparisons)."""
    import importlib

    try:
        import atheris
    except ImportError:
        atheris = None
    if atheris is not None:
        with atheris.instrument_imports(include=["twr"]):
            for name in TARGET_MODULES[target]:
                importlib.import_module(name)
    return atheris


# ---------------------------------------------------------------- targets

def _chunks(data: bytes, seed: int):
    rng = random.Random(seed)
    i = 0
    while i < len(data):
        n = rng.choice((1, 2, 7, 64, 1000))
        yield data[i:i + n]
        i += n


def t_decoder(data: bytes) -> None:
    from twr.link import Decoder, encode

    for dialect in ("auto", "binary", "text", "either"):
        dec = Decoder(dialect)
        got = []
        for c in _chunks(data, len(data)):
            got += dec.feed(c)
        st = dec.stats
        assert st["frames"] == len(got) or dialect == "either", (st["frames"], len(got))
        assert sum(st["by_message"].values()) == st["frames"]
        for m in got:
            for d in ("binary", "text"):
                back = Decoder(d).feed(encode(m.name, m.fields, m.seq, m.t_us, d))
                assert back == [m], (m, back)


def _sent_stream(data: bytes) -> tuple[bytes, set]:
    """Messages picked by ``data``, encoded, then damaged as a noisy link damages them."""
    from twr.link import CATALOG, encode
    from twr.link.catalog import example_fields

    names = sorted(CATALOG)
    rng = random.Random(int.from_bytes(data[:8].ljust(8, b"\0"), "little"))
    sent, out = set(), bytearray()
    for k, b in enumerate(data[8:200]):
        name = names[b % len(names)]
        fields = example_fields(name, b)
        dialect = "text" if b & 0x80 else "binary"
        frame = bytearray(encode(name, fields, seq=k, t_us=k * 997, dialect=dialect))
        sent.add((name, k, k * 997, json.dumps(fields, sort_keys=True)))
        action = rng.random()
        if action < 0.3:
            for _ in range(rng.randint(1, 3)):
                frame[rng.randrange(len(frame))] ^= 1 << rng.randrange(8)
        elif action < 0.5 and dialect == "binary":
            del frame[rng.randrange(len(frame))]
        elif action < 0.6:  # line noise, with no delimiter of either dialect in it
            out += bytes(rng.choice(b"\x01\x7f\xfe\x55\xaa#!") for _ in range(rng.randint(1, 12)))
        out += frame
    return bytes(out), sent


def t_sent(data: bytes) -> None:
    from twr.link import Decoder

    stream, sent = _sent_stream(data)
    for dialect in ("auto", "either"):
        for m in Decoder(dialect).feed(stream):
            key = (m.name, m.seq, m.t_us, json.dumps(m.fields, sort_keys=True))
            assert key in sent, f"decoded a message that was not sent: {m}"


def t_batch(data: bytes) -> None:
    import numpy as np

    from twr.link import Decoder, decode_batch

    stream = Decoder("binary").feed(data)
    chunked = Decoder("binary")
    assert [m for c in _chunks(data, 3) for m in chunked.feed(c)] == stream  # chunking-blind
    cols = decode_batch(data)
    want: dict[str, list] = {}
    for m in stream:
        want.setdefault(m.name, []).append(m)
    for name, ms in want.items():
        got = cols[name]
        assert len(got["seq"]) == len(ms), (name, len(got["seq"]), len(ms))
        assert np.array_equal(got["seq"], [m.seq for m in ms])
        assert np.array_equal(got["t_us"], [m.t_us for m in ms])
    assert sum(len(c["seq"]) for c in cols.columns.values()) == len(stream)


def t_commands(data: bytes) -> None:
    from twr.sim_devices.device import Device

    dev = Device("twip" if data[:1] < b"\x80" else "twmr", seed=1)
    for c in _chunks(data, 7):
        dev.receive(c)
        dev.advance(0.002)


# the file the inputs target writes; in the work folder of the run (see main)
_TMP = Path(tempfile.gettempdir()) / f"twr-fuzz-{os.getpid()}.input"


def t_inputs(data: bytes) -> None:
    from twr.calibrate import inputs
    from twr.common.errors import UserError
    from twr.identify import data as motor
    from twr.models.constants import COUNTS_PER_REV

    if data[:1] == b"M":  # an MCAP-looking file: magic, then fuzz
        body = b"\x89MCAP0\r\n" + data[1:]
    else:
        header = (b"t,ax,ay,az,gx,gy,gz\n", b"t,duty,current,count\n", b"t,duty,current,count,voltage\n",
                  b"")[data[0] % 4 if data else 3]
        body = header + data[1:]
    _TMP.write_bytes(body)
    for read in (lambda p: inputs.read(p), lambda p: motor.read(p, COUNTS_PER_REV)):
        try:
            read(_TMP)
        except UserError:
            pass


FUNCS = {"decoder": t_decoder, "sent": t_sent, "batch": t_batch, "commands": t_commands,
         "inputs": t_inputs}


# ---------------------------------------------------------------- seeds

def seeds(target: str) -> list[bytes]:
    """Starting inputs that reach deep: real frames, lines and files."""
    from twr.link import CATALOG, encode
    from twr.link.catalog import example_fields

    frames = [encode(n, example_fields(n, i), seq=i, t_us=i * 1000, dialect=d)
              for i, n in enumerate(CATALOG) for d in ("binary", "text")]
    if target == "inputs":
        imu = "".join(f"{i / 100},0,0,9.8,0.01,0,0\n" for i in range(150)).encode()
        rig = "".join(f"{i / 100},0.5,0.2,{i * 10}\n" for i in range(150)).encode()
        return [b"\x00" + imu, b"\x01" + rig, b"M" + b"\x00" * 64, b"\x03a,b\n1,2\n"]
    if target == "sent":
        return [bytes(range(64)), bytes(200), os.urandom(200)]
    if target == "commands":
        cmds = [encode(n, example_fields(n, 1), seq=1, dialect=d)
                for n, m in CATALOG.items() if m.direction == "pc->device" for d in ("binary", "text")]
        return [b"".join(cmds), cmds[0] + cmds[1]]
    return [b"".join(frames), b"".join(frames[::2]), frames[0] + b"\x00\x13\x37" + frames[2]]


# ---------------------------------------------------------------- engines

def _mutate(rng: random.Random, x: bytes) -> bytes:
    b = bytearray(x)
    for _ in range(rng.randint(1, 8)):
        op = rng.random()
        if op < 0.4 and b:
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
        elif op < 0.6 and b:
            del b[rng.randrange(len(b))]
        elif op < 0.8:
            b.insert(rng.randrange(len(b) + 1), rng.randrange(256))
        elif b:
            i = rng.randrange(len(b))
            b[i:i] = b[i:i + rng.randint(1, 32)]
    return bytes(b[:MAX_LEN])


def run_random(target: str, seconds: float) -> int:
    fn, corpus = FUNCS[target], seeds(target)
    rng = random.Random(0)
    n, end = 0, time.monotonic() + seconds
    for s in corpus:
        fn(s)
        n += 1
    while time.monotonic() < end:
        fn(_mutate(rng, rng.choice(corpus)))
        n += 1
    return n


def run_atheris(atheris, target: str, seconds: float, corpus: Path | None, work: Path) -> None:
    """libFuzzer's loop in this process; it exits the process when done (from C, so the
    parent, :func:`run_atheris_child`, reads its final statistics and cleans ``work``)."""
    global _TMP
    fn = FUNCS[target]
    _TMP = work / "input"
    seed_dir = work / "seeds"
    seed_dir.mkdir()
    for i, s in enumerate(seeds(target)):
        (seed_dir / f"seed{i}").write_bytes(s)
    dirs = [str(corpus)] if corpus else []
    argv = [sys.argv[0], f"-max_total_time={max(1, int(round(seconds)))}", "-print_final_stats=1",
            f"-max_len={MAX_LEN}", f"-artifact_prefix={os.getcwd()}/crash-{target}-", *dirs, str(seed_dir)]
    atheris.Setup(argv, fn)
    atheris.Fuzz()


def run_atheris_child(target: str, seconds: float, corpus: Path | None) -> int:
    """Run the atheris engine in a child and report its executions; its exit status."""
    import shutil
    import subprocess

    work = Path(tempfile.mkdtemp(prefix=f"twr-fuzz-{target}-"))
    cmd = [sys.executable, "-m", "twr.fuzz", target, "--seconds", str(seconds), "--engine", "_child",
           "--work", str(work)]
    if corpus:
        cmd += ["--corpus", str(corpus)]
    t0 = time.monotonic()
    try:
        proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, errors="replace")
        n = 0
        for line in proc.stderr:
            sys.stderr.write(line)
            if line.startswith("stat::number_of_executed_units:"):
                n = int(line.split(":")[-1])
        rc = proc.wait()
    finally:
        shutil.rmtree(work, ignore_errors=True)
    _report(target, "atheris", time.monotonic() - t0, n)
    return rc


def _report(target: str, engine: str, seconds: float, n: int) -> None:
    print(json.dumps({"target": target, "engine": engine, "seconds": round(seconds, 1),
                      "executions": n, "executions_per_s": round(n / max(seconds, 1e-9))}), flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m twr.fuzz", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("target", choices=TARGETS, help="what to fuzz")
    ap.add_argument("--seconds", type=float, default=60.0, help="how long to run (default 60)")
    ap.add_argument("--corpus", type=Path, help="a folder to keep interesting inputs in (atheris)")
    ap.add_argument("--engine", choices=("auto", "atheris", "random", "_child"), default="auto",
                    help="atheris when installed (default), or random mutations of the seeds")
    ap.add_argument("--work", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.engine == "_child":
        run_atheris(_instrumented(args.target), args.target, args.seconds, args.corpus, args.work)  # exits
    if args.engine != "random":
        try:
            import atheris  # noqa: F401
        except ImportError:
            if args.engine == "atheris":
                print("python -m twr.fuzz: atheris is not installed; pip install atheris, or "
                      "--engine random", file=sys.stderr)
                return 2
            print("python -m twr.fuzz: atheris is not installed: falling back to random mutations "
                  "of the seeds (no coverage guidance; pip install atheris for it)", file=sys.stderr)
        else:
            return run_atheris_child(args.target, args.seconds, args.corpus)
    try:
        t0 = time.monotonic()
        n = run_random(args.target, args.seconds)
        _report(args.target, "random", time.monotonic() - t0, n)
    finally:
        if _TMP.exists():
            _TMP.unlink()
    return 0
