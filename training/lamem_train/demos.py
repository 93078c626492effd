#!/usr/bin/python3
"""Reader for lamem tabletop demonstrations (docs/DATA.md).

A .lmdemo file is the 8 bytes b"LMDEMO1\\n" followed by records: a
little-endian uint32 byte length, then one protobuf-encoded
lamem.tabletop.pb.Episode (services/tabletop/demo.proto). Debian's
python3-protobuf is not installed on the build machine, so this module
decodes the protobuf wire format itself with the standard library (varints,
length-delimited fields, packed floats); numpy and PIL are used when present
for images.

    from lamem_train.demos import read_episodes
    for ep in read_episodes("demos.lmdemo"):
        ep["task"], ep["instruction"], ep["steps"][0]["action"], ep["steps"][0]["chunk"]

python3 training/lamem_train/demos.py demos.lmdemo  prints a summary.
"""
import struct
import sys

MAGIC = b"LMDEMO1\n"

# Field numbers (demo.proto).
_STEP = {1: ("t", "int"), 2: ("image", "bytes"), 3: ("action", "floats"), 4: ("chunk", "floats"),
         5: ("is_first", "bool"), 6: ("is_last", "bool"), 7: ("in_intro", "bool"),
         8: ("state", "floats"), 9: ("objects", "floats"), 10: ("pixels", "floats"),
         11: ("observation_state", "floats"), 12: ("after_success", "bool")}
_EPISODE = {1: ("task", "str"), 2: ("seed", "int"), 3: ("instruction", "str"), 4: ("image_size", "int"),
            5: ("image_encoding", "str"), 6: ("horizon", "int"), 7: ("action_dim", "int"), 8: ("success", "bool"),
            9: ("steps", "step"), 10: ("expert_seed", "int")}


def _varint(buf, pos):
    result = shift = 0
    while True:
        if pos >= len(buf):
            raise ValueError("truncated varint")
        b = buf[pos]
        pos += 1
        result |= (b & 0x7F) << shift
        if not b & 0x80:
            return result, pos
        shift += 7
        if shift > 63:
            raise ValueError("varint too long")


def _fields(buf):
    """Yields (field number, wire type, value) of one message."""
    pos = 0
    while pos < len(buf):
        key, pos = _varint(buf, pos)
        num, wt = key >> 3, key & 7
        if wt == 0:
            v, pos = _varint(buf, pos)
        elif wt == 1:
            v, pos = buf[pos:pos + 8], pos + 8
        elif wt == 2:
            n, pos = _varint(buf, pos)
            if pos + n > len(buf):
                raise ValueError("truncated field %d" % num)
            v, pos = buf[pos:pos + n], pos + n
        elif wt == 5:
            v, pos = buf[pos:pos + 4], pos + 4
        else:
            raise ValueError("unsupported wire type %d" % wt)
        yield num, wt, v


def _decode(buf, schema):
    out = {name: ([] if kind in ("floats", "step") else None) for name, kind in schema.values()}
    for num, wt, v in _fields(buf):
        if num not in schema:
            continue  # unknown fields are skipped, as protobuf does
        name, kind = schema[num]
        if kind == "int":
            out[name] = v
        elif kind == "bool":
            out[name] = bool(v)
        elif kind == "str":
            out[name] = bytes(v).decode("utf-8")
        elif kind == "bytes":
            out[name] = bytes(v)
        elif kind == "floats":
            if wt == 2:  # packed
                out[name].extend(struct.unpack("<%df" % (len(v) // 4), v))
            else:
                out[name].append(struct.unpack("<f", v)[0])
        elif kind == "step":
            out[name].append(_decode(v, _STEP))
    # proto3 defaults for absent scalars
    for name, kind in schema.values():
        if out[name] is None:
            out[name] = {"int": 0, "bool": False, "str": "", "bytes": b""}[kind]
    return out


def decode_image(step, episode):
    """The step's image as an HxWx3 uint8 RGB numpy array (needs numpy; PNG needs PIL)."""
    import numpy as np
    n = episode["image_size"]
    if episode["image_encoding"] == "rgb8":
        return np.frombuffer(step["image"], dtype=np.uint8).reshape(n, n, 3)
    import io
    from PIL import Image
    return np.asarray(Image.open(io.BytesIO(step["image"])).convert("RGB"))


def read_episodes(path):
    """Yields every episode of a .lmdemo file as a dict (see _EPISODE/_STEP)."""
    with open(path, "rb") as f:
        if f.read(8) != MAGIC:
            raise ValueError("%s: not a lamem demo file (bad magic)" % path)
        record = 0
        while True:
            head = f.read(4)
            if not head:
                return
            if len(head) != 4:
                raise ValueError("%s: truncated length of record %d" % (path, record))
            (n,) = struct.unpack("<I", head)
            body = f.read(n)
            if len(body) != n:
                raise ValueError("%s: truncated record %d" % (path, record))
            ep = _decode(memoryview(body), _EPISODE)
            h, d = ep["horizon"], ep["action_dim"]
            for s in ep["steps"]:
                if len(s["action"]) != d or len(s["chunk"]) != h * d:
                    raise ValueError("%s: record %d step %d: action/chunk size" % (path, record, s["t"]))
                s["chunk"] = [s["chunk"][k * d:(k + 1) * d] for k in range(h)]
            yield ep
            record += 1


def main(argv):
    if len(argv) != 2:
        print("usage: demos.py FILE.lmdemo", file=sys.stderr)
        return 2
    episodes = steps = objects = 0
    tasks = {}
    for ep in read_episodes(argv[1]):
        episodes += 1
        steps += len(ep["steps"])
        objects += sum(len(s["objects"]) // 9 for s in ep["steps"])
        tasks[ep["task"]] = tasks.get(ep["task"], 0) + 1
    print("episodes %d steps %d tasks %s objects %d" % (episodes, steps, " ".join("%s=%d" % kv for kv in sorted(tasks.items())),
                                                        objects))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
