"""Tests of hybrid_pin.study.files: a study's base and trajectory files, confined and bounded.

A trajectory outside the study's folders, a pipe, a 48 MB file or a base that is not a
description is refused, and no message quotes the content of a file it refused."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from _arms import EXCAVATOR_YAML
from _budget import hostile_budget
from _studies import foot_x_study_raw, small_study_raw

from hybrid_pin.exceptions import HybridPinError, StudyError
from hybrid_pin.study import study_from_dict

#: a line no error message may quote (the first line of a Unix password file)
SECRET = "root:x:0:0:root:/root:/bin/bash"


@pytest.fixture
def outside(tmp_path) -> Path:
    """A secret outside the study's folder."""
    folder = tmp_path / "private"
    folder.mkdir()
    secret = folder / "passwd.csv"
    secret.write_text(SECRET + "\ndaemon:x:1:1:daemon:/usr/sbin:/usr/sbin/nologin\n")
    return secret


def _trajectory_study(tmp_path: Path, file: str) -> dict:
    (tmp_path / "study").mkdir(exist_ok=True)
    return small_study_raw(evaluation={"trajectory": {"file": file}},
                           metrics=["peak_force"])


@pytest.mark.hostile
@pytest.mark.parametrize("name", ["/etc/passwd", "ABSOLUTE", "../private/passwd.csv",
                                  "../../../../../../../../etc/passwd", "LINK"])
def test_a_trajectory_outside_the_study_folder_is_refused_unread(name, tmp_path, outside):
    here = tmp_path / "study"
    raw = _trajectory_study(tmp_path, name)
    if name == "ABSOLUTE":
        raw["evaluation"]["trajectory"]["file"] = str(outside)
    if name == "LINK":  # a link inside the folder to a file outside it
        (here / "dig.csv").symlink_to(outside)
        raw["evaluation"]["trajectory"]["file"] = "dig.csv"
    with hostile_budget(), pytest.raises(StudyError) as err:
        study_from_dict(raw, here=here)
    assert err.value.field == "evaluation.trajectory.file"
    assert "root:" not in str(err.value) and "daemon" not in str(err.value)
    assert "relative path" in str(err.value) or "leaves" in str(err.value)


@pytest.mark.hostile
@pytest.mark.parametrize("content", ["t,q1\n0," + SECRET + "\n", "t," + SECRET + "\n0,1\n",
                                     "t,q1,q2,q3,q4\n0,1,2,3,4\n0.1,1,2," + SECRET + ",4\n"])
def test_a_trajectory_error_never_quotes_the_file(content, tmp_path):
    here = tmp_path / "study"
    raw = _trajectory_study(tmp_path, "notes.csv")
    (here / "notes.csv").write_text(content)
    with hostile_budget(), pytest.raises(StudyError) as err:
        study_from_dict(raw, here=here)
    assert err.value.field.startswith("evaluation.trajectory.file")
    assert "root:" not in str(err.value) and "/bin/bash" not in str(err.value)
    assert err.value.value == "notes.csv"


@pytest.fixture(scope="module")
def long_trajectory(tmp_path_factory) -> Path:
    """48 MB of a plausible trajectory: 560,000 rows (< the CSV reader's 1,000,000)."""
    rows = 48 * 2**20 // 90
    body = b"".join(b"%.6f,%.16f,%.16f,%.16f,%.16f\n" % (k * 1e-3, 0.1, -0.5, -0.8, -0.5)
                    for k in range(rows))
    path = tmp_path_factory.mktemp("traj") / "dig.csv"
    path.write_bytes(b"t,q1,q2,q3,q4\n" + body)
    assert 40 * 2**20 < path.stat().st_size < 64 * 2**20
    return path


@pytest.mark.hostile
def test_a_48_mb_trajectory_is_refused_from_its_row_count(tmp_path, long_trajectory):
    from hybrid_pin.study.spec import MAX_TRAJECTORY_SAMPLES

    here = tmp_path / "study"
    raw = _trajectory_study(tmp_path, "dig.csv")
    shutil.copy(long_trajectory, here / "dig.csv")
    with hostile_budget(), pytest.raises(StudyError, match=f"at most {MAX_TRAJECTORY_SAMPLES}"):
        study_from_dict(raw, here=here)


@pytest.mark.hostile
def test_a_base_that_is_not_a_description_is_never_quoted(tmp_path):
    """``base: pwb.yaml`` linked to /etc/passwd (found in review: its first 200 characters
    were quoted): refused naming the field and the kind of content, not the content."""
    link = tmp_path / "pwb.yaml"
    link.symlink_to("/etc/passwd")
    raw = small_study_raw()
    raw["base"] = "pwb.yaml"
    with hostile_budget(), pytest.raises(StudyError, match="YAML mapping") as err:
        study_from_dict(raw, source="t", here=tmp_path)
    assert "root:" not in str(err.value) and err.value.field == "base"


def test_pipes_are_refused_without_blocking(tmp_path):

    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    with pytest.raises(StudyError, match="regular"):  # a trajectory inside the study's folder
        study_from_dict(foot_x_study_raw(evaluation={"trajectory": {"file": "pipe.csv"}}), here=tmp_path)
    base = tmp_path / "pipe.yaml"
    os.mkfifo(base)
    with pytest.raises(HybridPinError, match="regular"):  # "a regular YAML file"
        study_from_dict(foot_x_study_raw(base=str(base)))


def test_a_trajectory_beside_the_base_description_is_allowed():
    """The shipped study's ``../dig.csv`` is outside the study's folder but inside its base
    description's: a trajectory may lie in either (the hostile tests above: nowhere else)."""
    here = EXCAVATOR_YAML.parent / "studies"
    raw = foot_x_study_raw(evaluation={"trajectory": {"file": "../dig.csv"}}, metrics=["peak_force"])
    study = study_from_dict(raw, here=here)
    assert study.evaluation.trajectory_file == str((EXCAVATOR_YAML.parent / "dig.csv").resolve())
    assert study.evaluation.trajectory[0].shape[1] == 4
