# The README's Python snippet runs as printed and ends at the Sec. 6.1.1 optimum.
import os
import re

import numpy as np

from conftest import SOURCE_DIR


def test_readme_python_snippet_runs(monkeypatch):
    text = open(os.path.join(SOURCE_DIR, "README.md")).read()
    section = text[text.index("### Python"):]
    snippet = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    monkeypatch.chdir(SOURCE_DIR)
    namespace = {}
    exec(compile(snippet, "README.md", "exec"), namespace)
    assert np.all(np.abs(namespace["r"].x - 0.35) <= 0.005)
    assert namespace["cl"]["J"] == namespace["ev"].J
