"""A corpus of hostile and damaged MCAP files, generated (no binaries in the repo).

``make_corpus(folder)`` writes every case and returns {name: path}. The cases are
the ones an adversarial pass found (issue 16): a flipped bit in a chunk, a chunk
whose length field is damaged, a file cut short, samples that are not objects or
lack fields or carry lists, huge integers, a constant ``t_s``, JSON nested 100k
deep, ``config.yaml`` attachments that are binary, invalid, ``!!python`` or an
alias bomb, decompression bombs (declared and undeclared), not-MCAP files.

Run as a script to write the corpus to a folder: ``python tests/hostile_mcap.py DIR``.
"""

from __future__ import annotations

import json
import struct
import sys
import zlib
from pathlib import Path
from typing import Any

import zstandard
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from tankctl.log.schema import SAMPLE_FIELDS, Event, Sample, schema_bytes
from tankctl.runtime.assembly import build_runtime
from tankctl.runtime.clock import VirtualClock
from tankctl.runtime.lockstep import sim_plan

MAGIC = b"\x89MCAP0\r\n"


def good_log(path: Path, duration_s: float = 450.0) -> Path:
    """A real lock-step run of the virtual tank (several 1000-sample chunks)."""
    plan = sim_plan(setpoint_pct=40.0, duration_s=duration_s)
    plan.log_path = path
    runtime, _ = build_runtime(plan, clock=VirtualClock())
    runtime.run()
    return path


def chunk_offsets(path: Path) -> list[tuple[int, int]]:
    """(start, length) of every chunk record, from the summary."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return [(c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes]


def _sample(t_s: float, k: int, **over: Any) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(SAMPLE_FIELDS, 0.0)
    row.update(t_s=t_s, k=k, mode="AUTO", controller="ntsmc", status="OK", setpoint_pct=40.0)
    row.update(over)
    return row


def crafted(path: Path, messages: list[bytes], attachment: bytes | None = None) -> Path:
    """A finished file with the tankctl channels and the given raw sample payloads,
    around 50 good samples (so a command has something to work on)."""
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="", library="hostile")
        sid = w.register_schema("tankctl.Sample", "jsonschema", schema_bytes(Sample))
        eid = w.register_schema("tankctl.Event", "jsonschema", schema_bytes(Event))
        sample_ch = w.register_channel("/tank/sample", "json", sid)
        event_ch = w.register_channel("/tank/event", "json", eid)
        w.add_metadata("run", {"period_s": "0.1", "controller": "ntsmc"})
        if attachment is not None:
            w.add_attachment(0, 0, "config.yaml", "application/yaml", attachment)
        payloads = [json.dumps(_sample(i * 0.1, i)).encode() for i in range(50)]
        payloads += messages
        payloads += [json.dumps(_sample(100 + i * 0.1, 1000 + i)).encode() for i in range(50)]
        for i, data in enumerate(payloads):
            w.add_message(sample_ch, log_time=i * 100_000_000, data=data, publish_time=0)
        event = {"t_s": 0.0, "kind": "run", "message": "hostile", "details": {}}
        w.add_message(event_ch, log_time=0, data=json.dumps(event).encode(), publish_time=0)
        w.finish()
    return path


def _raw_chunk(compressed: bytes, declared_size: int, crc: int = 0) -> bytes:
    body = struct.pack("<QQQI", 0, 0, declared_size, crc)
    body += struct.pack("<I", 4) + b"zstd" + struct.pack("<Q", len(compressed)) + compressed
    return struct.pack("<BQ", 6, len(body)) + body


def bomb(path: Path, *, declared: bool) -> Path:
    """One zstd chunk inflating to 1 GiB of zeros (~36 KB on disk). ``declared``: the
    chunk says so; otherwise it claims 64 KiB and the frame has no size."""
    cobj = zstandard.ZstdCompressor(level=3).compressobj()
    block = bytes(1 << 20)
    parts = [cobj.compress(block) for _ in range(1024)]
    parts.append(cobj.flush())
    compressed = b"".join(parts)
    size = (1 << 30) if declared else (64 << 10)
    header = struct.pack("<BQ", 1, 8) + struct.pack("<I", 0) + struct.pack("<I", 0)
    with open(path, "wb") as f:
        f.write(MAGIC + header + _raw_chunk(compressed, size))
    return path


def flip(src: Path, dst: Path, offset: int) -> Path:
    data = bytearray(src.read_bytes())
    data[offset] ^= 0x10
    dst.write_bytes(bytes(data))
    return dst


def make_corpus(folder: Path) -> dict[str, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    good = good_log(folder / "good.mcap")
    chunks = chunk_offsets(good)
    start3, len3 = chunks[2]
    raw = good.read_bytes()
    out = {"good": good}
    # one bit in the middle of chunk 3's compressed data
    out["bitflip-chunk3"] = flip(good, folder / "bitflip.mcap", start3 + len3 // 2)
    # chunk 3's length field: far past the end of the file
    bad_len = bytearray(raw)
    bad_len[start3 + 1 : start3 + 9] = struct.pack("<Q", 1 << 40)
    (folder / "badlength.mcap").write_bytes(bytes(bad_len))
    out["bad-length-chunk3"] = folder / "badlength.mcap"
    # a CRC that does not match (data intact)
    bad_crc = bytearray(raw)
    crc_at = start3 + 9 + 24
    bad_crc[crc_at : crc_at + 4] = struct.pack("<I", zlib.crc32(b"x"))
    (folder / "badcrc.mcap").write_bytes(bytes(bad_crc))
    out["bad-crc-chunk3"] = folder / "badcrc.mcap"
    # cut in the middle of chunk 5: a killed writer
    start5, len5 = chunks[4]
    (folder / "cut.mcap").write_bytes(raw[: start5 + len5 // 2])
    out["cut-in-chunk5"] = folder / "cut.mcap"
    deep = b'{"t_s": 5.0, "k": 50, "x": ' + b"[" * 100_000 + b"]" * 100_000 + b"}"
    bad_rows = {
        "sample-not-object": [b"[1, 2, 3]", b"42", b'"text"', b"null"],
        "sample-without-k": [json.dumps({k: v for k, v in _sample(5.0, 50).items() if k != "k"})],
        "sample-dict-values": [json.dumps(_sample(5.0, 50, level_pct={"a": 1}))],
        "sample-list-values": [json.dumps(_sample(5.0, 50, u_v=[1, 2]))],
        "sample-huge-int": [json.dumps(_sample(5.0, 10**400)), b'{"t_s": 1' + b"0" * 400 + b"}"],
        "sample-constant-t": [json.dumps(_sample(4.9, 49 + i)) for i in range(500)],
        "sample-deep-json": [deep],
        "sample-not-json": [b"\xff\xfe\x00garbage", b"{"],
    }
    for name, rows in bad_rows.items():
        data = [r if isinstance(r, bytes) else r.encode() for r in rows]
        out[name] = crafted(folder / f"{name}.mcap", data)
    alias_bomb = b"a: &a [x, x, x, x, x, x, x, x, x]\n" + b"".join(
        f"{n}: &{n} [{', '.join(['*' + p] * 9)}]\n".encode()
        for p, n in zip("abcdefgh", "bcdefghi", strict=True)
    )
    attachments = {
        "config-binary": bytes(range(256)) * 4,
        "config-invalid": b"run: [unclosed\n",
        "config-python-tag": b"run: !!python/object/apply:os.system ['echo pwned']\n",
        "config-alias-bomb": alias_bomb,
        "config-not-mapping": b"- just\n- a list\n",
    }
    for name, blob in attachments.items():
        out[name] = crafted(folder / f"{name}.mcap", [], attachment=blob)
    out["bomb-declared"] = bomb(folder / "bomb-declared.mcap", declared=True)
    out["bomb-undeclared"] = bomb(folder / "bomb-undeclared.mcap", declared=False)
    (folder / "empty.mcap").write_bytes(b"")
    out["empty"] = folder / "empty.mcap"
    (folder / "garbage.mcap").write_bytes(b"not an mcap file at all\n" * 100)
    out["garbage"] = folder / "garbage.mcap"
    (folder / "magic-only.mcap").write_bytes(MAGIC)
    out["magic-only"] = folder / "magic-only.mcap"
    return out


if __name__ == "__main__":
    for name, path in make_corpus(Path(sys.argv[1])).items():
        print(f"{name:20} {path} ({path.stat().st_size} bytes)")
