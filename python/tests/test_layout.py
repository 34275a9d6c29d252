"""The ctypes mirrors of the protocol against docs/USER_PROTOCOL.md.

Every table marked ``<!-- check: NAME -->`` in the document is parsed and compared with
``lfc_user.protocol``: type names, sizes and alignments, field offsets and sizes, constants,
request kinds, status codes and slots. The Rust side checks the same tables against its types
(``user_sim/tests/protocol_doc.rs``), so Python and Rust agree through the document.
"""

import ctypes
import os
import unittest
from pathlib import Path

from lfc_user import protocol as p

DOC = Path(os.environ.get("LFC_PROTOCOL_DOC", Path(__file__).resolve().parents[2] / "docs" / "USER_PROTOCOL.md"))

STRUCTS = {"RequestHeader": p.RequestHeader, "ResponseHeader": p.ResponseHeader, "Section": p.Section}
CTYPE_OF = {
    "u32": ctypes.c_uint32,
    "u64": ctypes.c_uint64,
    "[f64; 4]": ctypes.c_double * 4,
    "[Section; 8]": p.Section * 8,
    "[u8; 252]": ctypes.c_uint8 * 252,
}


def rows_after(line_text):
    """The body rows (header and separator dropped) of the first table after the line
    ``line_text``, cells trimmed, backticks removed."""
    lines = DOC.read_text(encoding="utf-8").splitlines()
    stripped = [line.strip() for line in lines]
    if line_text not in stripped:
        raise AssertionError(f"{DOC}: no line {line_text!r}")
    rows = []
    for t in stripped[stripped.index(line_text) + 1 :]:
        if not t.startswith("|"):
            if rows:
                break
            continue
        rows.append([c.strip().replace("`", "") for c in t.strip("|").split("|")])
    assert len(rows) > 2, f"the table after {line_text!r} is empty"
    assert set("".join(rows[1])) <= {"-"}, f"the table after {line_text!r}: second row is not a separator"
    return rows[2:]


def table(name):
    """The body rows of the table marked ``<!-- check: name -->``."""
    return rows_after(f"<!-- check: {name} -->")


class Layout(unittest.TestCase):
    def test_types(self):
        rows = table("types")
        seen = set()
        for name, type_name, size, align in rows:
            seen.add(name)
            if name == "payload element":
                self.assertEqual(type_name, "u64")
                self.assertEqual(ctypes.sizeof(ctypes.c_uint64), int(size))
                self.assertEqual(ctypes.alignment(ctypes.c_uint64), int(align))
                try:
                    import iceoryx2
                except ImportError:
                    continue
                self.assertEqual(iceoryx2.get_type_name(ctypes.c_uint64), "u64")
                continue
            cls = STRUCTS[name]
            self.assertEqual(cls.type_name(), type_name, name)
            self.assertEqual(ctypes.sizeof(cls), int(size), name)
            self.assertEqual(ctypes.alignment(cls), int(align), name)
        self.assertEqual(seen, {"RequestHeader", "ResponseHeader", "Section", "payload element"})

    def test_fields(self):
        rows = table("fields")
        documented = {}
        for path, type_, offset, size in rows:
            struct, field = path.split(".")
            cls = STRUCTS[struct]
            descriptor = getattr(cls, field)
            self.assertEqual(descriptor.offset, int(offset), path)
            self.assertEqual(descriptor.size, int(size), path)
            declared = dict(cls._fields_)[field]
            self.assertEqual(ctypes.sizeof(declared), ctypes.sizeof(CTYPE_OF[type_]), path)
            documented.setdefault(struct, []).append(field)
        for struct, cls in STRUCTS.items():
            self.assertEqual(documented[struct], [f for f, _ in cls._fields_], f"{struct}: every field, in order")
            last = getattr(cls, cls._fields_[-1][0])
            self.assertEqual(last.offset + last.size, ctypes.sizeof(cls), f"{struct}: no padding at the end")

    def test_constants(self):
        values = {
            "PROTOCOL_VERSION": p.PROTOCOL_VERSION,
            "MAX_SECTIONS": p.MAX_SECTIONS,
            "MESSAGE_CAPACITY": p.MESSAGE_CAPACITY,
            "EVENT_DATA": p.EVENT_DATA,
            "EVENT_DROPPED": p.EVENT_DROPPED,
            "EVENT_DEAD": p.EVENT_DEAD,
            "EVENT_ID_MAX": p.EVENT_ID_MAX,
            "correct::ACCEPT": p.Correct.ACCEPT,
            "correct::CORRECTED": p.Correct.CORRECTED,
        }
        rows = table("constants")
        self.assertEqual({r[0] for r in rows}, set(values))
        for name, value, _meaning in rows:
            self.assertEqual(values[name], int(value), name)

    def test_kinds_and_codes(self):
        for name, value, _ in table("kinds"):
            self.assertEqual(getattr(p.Kind, name), int(value), name)
        rows = table("codes")
        for name, value, _ in rows:
            self.assertEqual(getattr(p.Status, name), int(value), name)
            self.assertEqual(p.Status.name(int(value)), name)
        self.assertEqual(len(rows), len([k for k in vars(p.Status) if k.isupper()]))

    def test_slots(self):
        classes = {"CORRECT": p.Correct, "SCORE": p.Score}
        for message, _direction, slot, name, type_, _elements in table("slots"):
            self.assertEqual(getattr(classes[message], name), int(slot), f"{message} {name}")
            self.assertIn(type_, ("u32", "f64"))

    def test_qos_values_match_the_document(self):
        rows = {r[0]: r[1] for r in rows_after("### QoS")}
        self.assertEqual(int(rows["request-response max_nodes"]), p.MAX_NODES)
        self.assertEqual(int(rows["event max_listeners / max_notifiers"].split("/")[0]), 2)
        self.assertEqual(int(rows["event event_id_max_value"]), p.EVENT_ID_MAX)
        self.assertEqual(int(rows["event notifier_dead_event"]), p.EVENT_DEAD)
        self.assertEqual(int(rows["event notifier_dropped_event"]), p.EVENT_DROPPED)
        self.assertTrue(rows["server/client initial_max_slice_len"].startswith(str(p.INITIAL_SLICE_WORDS)))


if __name__ == "__main__":
    unittest.main()
