"""The README's Python example runs exactly as written."""

import re

from conftest import ROOT


def test_readme_python_example():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"<!-- python-example -->\n```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1, "the README marks one Python example with <!-- python-example -->"
    exec(compile(blocks[0], "README.md", "exec"), {"__name__": "readme"})
