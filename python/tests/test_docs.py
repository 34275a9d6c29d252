"""The Python example of docs/USER_PROTOCOL.md and of the README is python/examples/minimal_user.py,
verbatim (the file is the one the tests run)."""

import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


class Docs(unittest.TestCase):
    def test_the_documented_example_is_the_example_file(self):
        example = (ROOT / "python" / "examples" / "minimal_user.py").read_text(encoding="utf-8")
        marker = "<!-- check: python-example -->\n```python\n"
        for doc in (ROOT / "docs" / "USER_PROTOCOL.md", ROOT / "README.md"):
            text = doc.read_text(encoding="utf-8")
            self.assertIn(marker, text, doc)
            block = text.split(marker, 1)[1].split("```\n", 1)[0]
            self.assertEqual(block, example, doc)


if __name__ == "__main__":
    unittest.main()
