"""Reading and writing payload sections, and the answers of a Responder, without iceoryx2.

A request is laid out in a ctypes buffer exactly as it would lie in shared memory (header,
then the payload words), so these tests check what the server sends back for each kind of
request, good and bad, byte for byte where it matters.
"""

import ctypes
import unittest

from lfc_user import protocol as p
from lfc_user.server import Responder, Task


def request(kind, layout=None, version=p.PROTOCOL_VERSION, scalars=(0.0, 0.0, 0.0, 0.0), sequence=7, extra_words=0):
    """A request header and its payload buffer (kept alive by the caller)."""
    layout = layout or p.Layout()
    header = p.RequestHeader(version=version, kind=kind, sequence=sequence)
    for i, x in enumerate(scalars):
        header.scalars[i] = x
    words = layout.words() + extra_words
    buf = (ctypes.c_uint64 * max(words, 1))()
    layout.write(ctypes.addressof(buf), header)
    return header, buf, words


def answer(responder, header, buf, words):
    return responder.respond(header, ctypes.addressof(buf), words)


def correct_request(task=(8, 12), path=(8, 12), w=None, u=None, iteration=1.0):
    layout = (
        p.Layout()
        .u32(p.Correct.TASK, list(task))
        .u32(p.Correct.PATH, list(path))
        .f64(p.Correct.W, w if w is not None else [1.0] * 6)
        .f64(p.Correct.U, u if u is not None else [1.0] * 7)
    )
    return request(p.Kind.CORRECT, layout, scalars=(iteration, 0.0, 0.0, 0.0))


def read_back(header, layout):
    """Write a response's layout to a buffer and read it with a PayloadReader."""
    buf = (ctypes.c_uint64 * max(layout.words(), 1))()
    layout.write(ctypes.addressof(buf), header)
    return p.PayloadReader(ctypes.addressof(buf), layout.words(), header.sections), buf


class Sections(unittest.TestCase):
    def test_round_trip_u32_packed_two_per_word_and_f64(self):
        layout = p.Layout().u32(0, [1, 2, 3]).f64(1, [0.5, -2.0]).u32(2, [])
        header = p.ResponseHeader()
        reader, buf = read_back(header, layout)
        self.assertEqual(list(reader.u32(0)), [1, 2, 3])
        self.assertEqual(list(reader.f64(1)), [0.5, -2.0])
        self.assertEqual(list(reader.u32(2)), [])
        # u32 section: 3 elements in 2 words, zero padded; the f64 section starts at word 2.
        self.assertEqual((header.sections[0].offset, header.sections[0].len), (0, 3))
        self.assertEqual((header.sections[1].offset, header.sections[1].len), (2, 2))
        self.assertEqual(buf[0], 1 | (2 << 32))
        self.assertEqual(buf[1], 3)

    def test_a_section_outside_the_payload_is_malformed(self):
        header = p.RequestHeader()
        header.sections[1].offset = 3
        header.sections[1].len = 4
        with self.assertRaises(p.RequestError) as e:
            p.PayloadReader(0, 4, header.sections)
        self.assertEqual(e.exception.status, p.Status.MALFORMED)
        self.assertIn("section 1", e.exception.message)
        # Inside as u32 (2 words) but not as f64 (4 words): reading it as f64 is malformed.
        header.sections[1].offset = 2
        buf = (ctypes.c_uint64 * 4)()
        reader = p.PayloadReader(ctypes.addressof(buf), 4, header.sections)
        self.assertEqual(len(reader.u32(1)), 4)
        with self.assertRaises(p.RequestError):
            reader.f64(1)

    def test_values_that_do_not_fit_u32_are_refused(self):
        with self.assertRaises(p.RequestError) as e:
            p.Layout().u32(0, [2**32])
        self.assertEqual(e.exception.status, p.Status.INVALID_VALUE)

    def test_message_is_cut_at_a_character_boundary(self):
        h = p.ResponseHeader()
        h.set_message("é" * 200)  # 400 bytes
        self.assertLessEqual(h.message_len, p.MESSAGE_CAPACITY)
        self.assertEqual(h.message_len % 2, 0)
        self.assertEqual(h.text(), "é" * (h.message_len // 2))


class Answers(unittest.TestCase):
    def setUp(self):
        self.calls = []

        def correct(task, presented, weights):
            self.calls.append((task, list(presented), list(weights.w), list(weights.u)))
            return [task.start, 9, task.goal]

        self.responder = Responder(correct, info="test user", cells=6, vertices=24)

    def test_hello_gives_version_pid_and_info(self):
        import os

        h, _ = answer(self.responder, *request(p.Kind.HELLO))
        self.assertEqual((h.status, h.kind, h.sequence), (p.Status.OK, p.Kind.HELLO, 7))
        self.assertEqual(list(h.scalars)[:2], [1.0, float(os.getpid())])
        self.assertEqual(h.text(), "test user")

    def test_correct_passes_task_path_and_weights_and_sends_the_correction(self):
        h, layout = answer(self.responder, *correct_request(w=[1, 2, 3, 4, 5, 6], iteration=4.0))
        self.assertEqual((h.status, h.flags), (p.Status.OK, p.Correct.CORRECTED))
        task, presented, w, u = self.calls[0]
        self.assertEqual(task, Task(8, 12, 4))
        self.assertEqual((presented, w, u), ([8, 12], [1, 2, 3, 4, 5, 6], [1.0] * 7))
        reader, _ = read_back(h, layout)
        self.assertEqual(list(reader.u32(p.Correct.CORRECTION)), [8, 9, 12])
        self.assertGreaterEqual(h.scalars[0], 0.0)

    def test_accept_is_flags_zero_and_no_payload(self):
        r = Responder(lambda t, path, w: None)
        h, layout = answer(r, *correct_request())
        self.assertEqual((h.status, h.flags, layout.words()), (p.Status.OK, p.Correct.ACCEPT, 0))

    def assert_error(self, req, status, text):
        h, layout = answer(self.responder, *req)
        self.assertEqual(h.status, status, h.text())
        self.assertIn(text, h.text())
        self.assertEqual((h.flags, layout.words(), h.sequence), (0, 0, 7))
        self.assertEqual([h.sections[i].len for i in range(p.MAX_SECTIONS)], [0] * p.MAX_SECTIONS)

    def test_bad_requests_get_the_documented_codes(self):
        self.assert_error(request(p.Kind.HELLO, version=2), p.Status.BAD_VERSION, "version 2")
        self.assert_error(request(p.Kind.PLAN), p.Status.UNKNOWN_KIND, "kind 10")
        self.assert_error(correct_request(task=(8, 12, 16)), p.Status.MALFORMED, "TASK")
        self.assert_error(correct_request(u=[1.0] * 6), p.Status.MALFORMED, "U")
        self.assert_error(correct_request(w=[1.0] * 5), p.Status.MALFORMED, "W")
        self.assert_error(correct_request(w=[1, 1, -1, 1, 1, 1]), p.Status.INVALID_VALUE, "-1")
        self.assert_error(correct_request(w=[1, 1, float("nan"), 1, 1, 1]), p.Status.INVALID_VALUE, "nan")
        self.assert_error(correct_request(iteration=1.5), p.Status.INVALID_VALUE, "whole number")
        self.assert_error(correct_request(path=(8, 99)), p.Status.OUT_OF_RANGE, "vertex 99")
        self.assert_error(correct_request(path=()), p.Status.INVALID_VALUE, "empty")
        self.assert_error(request(p.Kind.SCORE), p.Status.UNSUPPORTED, "no hidden truth")
        self.assertEqual(self.calls, [], "no bad request reached the user's function")

    def test_a_failing_user_function_is_answered_failed(self):
        def broken(task, presented, weights):
            raise KeyError("oops")

        h, _ = answer(Responder(broken), *correct_request())
        self.assertEqual(h.status, p.Status.FAILED)
        self.assertIn("KeyError", h.text())
        h, _ = answer(Responder(lambda t, path, w: "not a path"), *correct_request())
        self.assertEqual(h.status, p.Status.FAILED)
        h, _ = answer(Responder(lambda t, path, w: [1, -1]), *correct_request())
        self.assertEqual(h.status, p.Status.INVALID_VALUE)

    def test_misused_errors_and_bad_return_values_are_answered_not_raised(self):
        cases = [
            (lambda t, path, w: (_ for _ in ()).throw(p.RequestError(p.Status.OK, "fine?")), p.Status.FAILED),
            (lambda t, path, w: (_ for _ in ()).throw(p.RequestError("INVALID", ValueError("x"))), p.Status.FAILED),
            (lambda t, path, w: (_ for _ in ()).throw(p.RequestError(-1, "x")), p.Status.FAILED),
            (lambda t, path, w: [8, 1.7], p.Status.INVALID_VALUE),
            (lambda t, path, w: [8, True], p.Status.INVALID_VALUE),
            (lambda t, path, w: "812", p.Status.FAILED),
        ]
        for fn, status in cases:
            h, layout = answer(Responder(fn), *correct_request())
            self.assertEqual((h.status, h.flags, layout.words()), (status, 0, 0), h.text())
        h, _ = answer(self.responder, *correct_request(iteration=2.0**60))
        self.assertEqual(h.status, p.Status.INVALID_VALUE)

    def test_an_empty_section_outside_the_payload_is_malformed_too(self):
        header, buf, words = request(p.Kind.HELLO)
        header.sections[3].offset = 100
        h, _ = answer(self.responder, header, buf, words)
        self.assertEqual(h.status, p.Status.MALFORMED)

    def test_score_reads_tasks_and_paths_and_zeroes_tiny_errors(self):
        got = []

        def score(tasks, paths):
            got.append((tasks, [list(x) for x in paths]))
            return [0.25, 1e-12]

        r = Responder(lambda *a: None, score)
        layout = p.Layout().u32(p.Score.TASKS, [1, 2, 3, 4]).u32(p.Score.PATH_OFFSETS, [0, 2, 3]).u32(p.Score.VERTICES, [1, 2, 4])
        h, out = answer(r, *request(p.Kind.SCORE, layout))
        self.assertEqual(h.status, p.Status.OK, h.text())
        self.assertEqual(got, [([Task(1, 2), Task(3, 4)], [[1, 2], [4]])])
        reader, _ = read_back(h, out)
        self.assertEqual(list(reader.f64(p.Score.ERRORS)), [0.25, 0.0])
        bad = p.Layout().u32(p.Score.TASKS, [1, 2]).u32(p.Score.PATH_OFFSETS, [0, 5]).u32(p.Score.VERTICES, [1, 2])
        h, _ = answer(r, *request(p.Kind.SCORE, bad))
        self.assertEqual(h.status, p.Status.MALFORMED)
        nan = Responder(lambda *a: None, lambda tasks, paths: [float("nan")] * len(tasks))
        h, _ = answer(nan, *request(p.Kind.SCORE, layout))
        self.assertEqual(h.status, p.Status.FAILED)
        self.assertIn("finite", h.text())
        odd = p.Layout().u32(p.Score.TASKS, [1, 2, 3]).u32(p.Score.PATH_OFFSETS, [0, 1]).u32(p.Score.VERTICES, [1])
        h, _ = answer(r, *request(p.Kind.SCORE, odd))
        self.assertEqual(h.status, p.Status.MALFORMED)
        self.assertEqual(len(got), 1)


if __name__ == "__main__":
    unittest.main()


class RandomRequests(unittest.TestCase):
    """Damaged and random requests: every one gets a response, none raises."""

    def test_random_headers_and_payloads_never_raise(self):
        import random

        rng = random.Random(11)
        responder = Responder(lambda t, path, w: list(path), lambda tasks, paths: [0.0] * len(tasks), cells=6, vertices=24)
        kinds = [p.Kind.HELLO, p.Kind.CORRECT, p.Kind.SCORE, p.Kind.SHUTDOWN, p.Kind.PLAN, 12345]
        statuses = set()
        for _ in range(3000):
            words = rng.choice([0, 1, 3, 8, 40])
            buf = (ctypes.c_uint64 * max(words, 1))(*[rng.getrandbits(64) for _ in range(max(words, 1))])
            header = p.RequestHeader(version=rng.choice([1, 1, 1, 0, 2**32 - 1]), kind=rng.choice(kinds), sequence=rng.getrandbits(64))
            for i in range(4):
                header.scalars[i] = rng.choice([0.0, 1.0, 3.0, -1.0, 0.5, float("nan"), 1e300])
            for slot in range(p.MAX_SECTIONS):
                header.sections[slot].offset = rng.choice([0, 1, 2, rng.getrandbits(32)])
                header.sections[slot].len = rng.choice([0, 1, 2, 6, 7, rng.getrandbits(32)])
            response, layout = responder.respond(header, ctypes.addressof(buf), words)
            self.assertEqual((response.kind, response.sequence), (header.kind, header.sequence))
            if response.status != p.Status.OK:
                self.assertEqual(layout.words(), 0)
                self.assertGreater(response.message_len, 0)
            statuses.add(response.status)
        self.assertTrue({p.Status.OK, p.Status.MALFORMED, p.Status.BAD_VERSION, p.Status.UNKNOWN_KIND} <= statuses, statuses)
