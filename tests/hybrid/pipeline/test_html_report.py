"""The HTML report opens offline in headless Chromium and draws the cloud."""

from __future__ import annotations

import shutil
import subprocess

import cv2
import numpy as np
import pytest

from hybrid.data.taxonomy import DEFAULT_TAXONOMY
from hybrid.report.html import render_html
from hybrid.report.outputs import write_outputs

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def test_page_embeds_report_and_escapes_script_end(labeler, room):
    result = labeler.label(room)
    report = result.to_report(room)
    report["input"]["name"] = "</script><b>x"
    page = render_html(report, room.xyz, DEFAULT_TAXONOMY.color_table()[result.labels],
                       np.zeros((len(room), 3), np.uint8), max_points=1000)
    assert page.count("</script>") == 3  # the two data blocks and the program, nothing else
    assert "{{" not in page
    assert "1000 of 6000 points shown" in page


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (scripts/setup.sh "
                                             "installs Debian's chromium package)")
def test_report_renders_in_headless_chromium(tmp_path, labeler, room):
    result = labeler.label(room)
    paths = write_outputs(tmp_path, room, result, source="office_3.ply", png=False, html=True)
    shot = tmp_path / "shot.png"
    subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                    "--no-first-run", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync",
                    f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1400,1000",
                    "--virtual-time-budget=10000", f"--screenshot={shot}",
                    paths["html"].as_uri()], check=True, capture_output=True, timeout=120)
    image = cv2.cvtColor(cv2.imread(str(shot)), cv2.COLOR_BGR2RGB)
    # pixels painted in the colours of the predicted classes: the 3D view is not blank
    colors = DEFAULT_TAXONOMY.color_table()[np.unique(result.labels)]
    painted = (image[:, :, None, :] == colors[None, None]).all(-1).any(-1)
    swatches = 11 * 11 * len(colors)  # the class table's colour squares
    assert painted.sum() > swatches + 2000
