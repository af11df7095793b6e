"""Design studies: sweep parameters of an arm description and record metrics per candidate.

:func:`load_study` reads and validates a study file (:mod:`hybrid_pin.study.spec`),
:func:`candidates` samples it (:mod:`hybrid_pin.study.sampling`), :func:`evaluate_candidate`
builds and evaluates one candidate (:mod:`hybrid_pin.study.evaluate`), :func:`run` evaluates
them all, on Dask or in-process, into a resumable Parquet table (:mod:`hybrid_pin.study.runner`).
"""

from hybrid_pin.study.evaluate import build_candidate, evaluate_candidate, evaluate_chunk
from hybrid_pin.study.runner import run
from hybrid_pin.study.spec import (
    METRICS,
    Candidate,
    Study,
    candidate_count,
    candidate_key,
    candidates,
    load_study,
    study_from_dict,
)

__all__ = ["METRICS", "Candidate", "Study", "build_candidate", "candidate_count", "candidate_key",
           "candidates", "evaluate_candidate", "evaluate_chunk", "load_study", "run",
           "study_from_dict"]
