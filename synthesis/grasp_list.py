"""The former home of the planner and the grasp-list format, split by issue 22.

Planning (Algorithm 4) is :mod:`synthesis.planning`; the grasp-list format
:mod:`synthesis.formats.grasp_list`, the frame file :mod:`synthesis.formats.frame` and what
the documents share :mod:`synthesis.formats.documents`. This module only re-exports their
names for the modules that still import them from here (``synthesis.execution`` and
``synthesis.evaluation``, ``datasets.practice``); new code imports from the new homes.
"""

from graspkb.synthesis.formats.documents import (
    MAX_DOCUMENT_DEPTH,
    check_depth,
    document_errors,
    document_name,
    document_path,
    read_document,
)
from graspkb.synthesis.formats.frame import load_frame, save_frame
from graspkb.synthesis.formats.grasp_list import (
    GraspCandidate,
    object_parts,
    read_grasp_list,
    write_grasp_list,
)
from graspkb.synthesis.planning.query import (
    MIN_POINTS,
    GraspQuery,
    query_points,
    synthesize,
    synthesize_query,
)

__all__ = [
    "GraspCandidate",
    "GraspQuery",
    "MAX_DOCUMENT_DEPTH",
    "MIN_POINTS",
    "check_depth",
    "document_errors",
    "document_name",
    "document_path",
    "load_frame",
    "object_parts",
    "query_points",
    "read_document",
    "read_grasp_list",
    "save_frame",
    "synthesize",
    "synthesize_query",
    "write_grasp_list",
]
