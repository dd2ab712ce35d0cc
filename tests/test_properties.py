"""Property-based tests of the decoder: it never raises, never lies, and counts honestly."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import f32, messages
from twr.link.catalog import CATALOG
from twr.link.catalog import example_fields

from twr import link

NO_HELLO = tuple(n for n in CATALOG if n != "hello")  # hello restarts the sequence counters


def _expected(fields, name):
    m = CATALOG[name]
    return {f.name: (f32(v) if f.wire == "f32" else v) for f, v in zip(m.fields, fields.values())}


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=3000), st.sampled_from(["auto", "binary", "text"]))
def test_arbitrary_bytes_never_raise(data, dialect):
    dec = link.Decoder(dialect)
    for i in range(0, len(data), 17):
        for m in dec.feed(data[i:i + 17]):
            assert m.name in CATALOG
    assert dec.stats["frames"] == sum(dec.stats["by_message"].values())
    link.decode_batch(data)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(messages(), st.binary(max_size=40)), min_size=1, max_size=25),
       st.sampled_from(["binary", "text"]), st.data())
def test_frames_in_garbage_all_come_back(items, dialect, data):
    stream = bytearray(data.draw(st.binary(max_size=40)))
    want = []
    for (name, fields, seq, t_us), garbage in items:
        if dialect == "text":  # a '$' in the noise would open a line that the next '$' cuts
            garbage = garbage.replace(b"$", b"#")
        stream += link.encode(name, fields, seq, t_us, dialect=dialect) + garbage
        want.append((name, seq, t_us, _expected(fields, name)))
    if dialect == "text":
        stream += b"\r\n"
    cuts = sorted(data.draw(st.lists(st.integers(0, len(stream)), max_size=30)))
    dec = link.Decoder("auto")
    got = []
    for a, b in zip([0, *cuts], [*cuts, len(stream)]):
        got += dec.feed(bytes(stream[a:b]))
    got = [(m.name, m.seq, m.t_us, m.fields) for m in got]
    assert got == want


@settings(max_examples=100, deadline=None)
@given(st.lists(st.booleans(), min_size=2, max_size=300), st.sampled_from(NO_HELLO),
       st.sampled_from(["binary", "text"]), st.integers(0, 0xFFFF))
def test_sequence_gaps_equal_frames_removed(keep, name, dialect, seq0):
    keep[0] = True  # the first frame sets the reference
    keep[-1] = True  # a gap is only visible once a later frame arrives
    fields = example_fields(name)
    stream = b"".join(link.encode(name, fields, seq=(seq0 + i) & 0xFFFF, dialect=dialect)
                      for i, k in enumerate(keep) if k)
    dec = link.Decoder()
    dec.feed(stream)
    assert dec.stats["lost"] == keep.count(False)
    assert dec.stats["frames"] == keep.count(True)
    if dialect == "binary":
        assert link.decode_batch(stream).stats["lost"] == keep.count(False)


def _corrupted_stream(n, seed):
    """n frames of every message, each with one byte (delimiter included) replaced."""
    rng = np.random.default_rng(seed)
    frames = [link.encode(nm, example_fields(nm, i), seq=i, t_us=i * 997)
              for i in range(40) for nm in CATALOG]
    lens = np.array([len(f) for f in frames])
    offs = np.concatenate([[0], np.cumsum(lens)[:-1]])
    pool = np.frombuffer(b"".join(frames), np.uint8)
    pick = rng.integers(0, len(frames), n)
    ln = lens[pick]
    starts = np.concatenate([[0], np.cumsum(ln)[:-1]])
    stream = pool[np.repeat(offs[pick] - starts, ln) + np.arange(ln.sum())]
    pos = starts + (rng.random(n) * ln).astype(np.int64)
    stream[pos] = (stream[pos].astype(np.int64) + rng.integers(1, 256, n)) % 256
    return stream.tobytes()


def test_a_million_single_byte_corruptions_give_no_false_frame():
    stream = _corrupted_stream(1_000_000, seed=11)
    assert link.decode_batch(stream).stats["frames"] == 0


def test_single_byte_corruptions_streaming_decoder():
    stream = _corrupted_stream(100_000, seed=12)
    dec = link.Decoder("binary")
    for i in range(0, len(stream), 4096):
        assert dec.feed(stream[i:i + 4096]) == []


def test_text_single_byte_corruptions_give_no_false_line():
    rng = np.random.default_rng(5)
    lines = [link.encode(n, example_fields(n, i), seq=i, dialect="text") for i in range(20) for n in CATALOG]
    false = 0
    for _ in range(20_000):
        orig = lines[int(rng.integers(len(lines)))]
        line = bytearray(orig)
        k = int(rng.integers(len(line)))
        line[k] = (line[k] + int(rng.integers(1, 256))) % 256
        # CR turned into LF leaves the line intact: that message is true, not false
        truth = link.Decoder("text").feed(orig)
        false += sum(m not in truth for m in link.Decoder("text").feed(bytes(line)))
    assert false == 0
