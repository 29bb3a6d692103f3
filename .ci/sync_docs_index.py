"""Write docs/index.md from README.md (the site's home page is the README with site-relative links).

python .ci/sync_docs_index.py
"""

from __future__ import annotations

import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def index_text(readme: str) -> str:
    text = readme.replace("](docs/", "](").replace("(docs/img/", "(img/")
    text = text.replace("[CITATION.cff](CITATION.cff)", "`CITATION.cff`")
    return text.replace("[license](LICENSE)", "license (`LICENSE`)")


if __name__ == "__main__":
    with open(os.path.join(ROOT, "README.md")) as f:
        text = index_text(f.read())
    with open(os.path.join(ROOT, "docs", "index.md"), "w") as f:
        f.write(text)
