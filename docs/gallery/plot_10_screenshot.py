"""
A meshcat screenshot
====================

:func:`hybrid_pin.visualization.build_scene` records the forging robot's scene,
:meth:`~hybrid_pin.visualization.Scene.write_html` writes the self-contained page and
:func:`hybrid_pin.visualization.write_screenshot` renders it with headless Chromium into a
PNG (how the picture on the front page was made). Where Chromium is not installed the
example says so and draws nothing.
"""

import shutil
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import hybrid_pin
from hybrid_pin.visualization import build_scene, write_screenshot

robot = hybrid_pin.load("../../robots/forging/forging.yaml")
folder = Path(tempfile.mkdtemp())
html = build_scene(robot, np.array([0.5, 0.1, 0.15, 0.0])).write_html(folder / "forging.html")
if shutil.which("chromium") is None:
    print("Chromium is not installed: no screenshot (apt-get install chromium)")
else:
    png = write_screenshot(html, folder / "forging.png", size=(640, 480))
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    ax.imshow(plt.imread(png))
    ax.set_axis_off()
    fig.tight_layout()
