"""The chapters' stored pictures in a palette: the same picture, fewer bytes, the text outputs untouched."""
import base64
import io
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from mirrorlab.course.images import compact_notebook  # noqa: E402


def _png() -> bytes:
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot(np.sin(np.linspace(0, 6, 200)), label="sin")
    ax.legend()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


def test_a_notebooks_pictures_get_smaller_and_its_text_stays(tmp_path):
    png = _png()
    text = {"output_type": "stream", "name": "stdout", "text": ["mean error 3.2 mm\n"]}
    picture = {"output_type": "display_data", "metadata": {},
               "data": {"image/png": base64.b64encode(png).decode() + "\n", "text/plain": ["<Figure>"]}}
    nb = {"cells": [{"cell_type": "code", "source": [], "metadata": {}, "execution_count": 1,
                     "outputs": [text, picture]}], "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    path = tmp_path / "ch.ipynb"
    path.write_text(json.dumps(nb, indent=1) + "\n")
    before, after = compact_notebook(path)
    assert after < before
    out = json.loads(path.read_text())["cells"][0]["outputs"]
    assert out[0] == text and out[1]["data"]["text/plain"] == ["<Figure>"]
    small = base64.b64decode(out[1]["data"]["image/png"])
    old, new = (np.asarray(Image.open(io.BytesIO(b)).convert("RGB"), dtype=float) for b in (png, small))
    assert len(small) < len(png) and old.shape == new.shape and np.abs(old - new).mean() < 2  # the same picture
    assert compact_notebook(path) == (after, after)  # once is enough: nothing to gain a second time
