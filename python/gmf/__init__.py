# SPDX-License-Identifier: MIT
"""gmf: registration of 3-D scans with learned, image-aware correspondence outlier rejection.

The C++ library's pipeline on numpy arrays::

    import gmf
    src = gmf.read_point_cloud("cloud_bin_6.ply")
    tgt = gmf.read_point_cloud("cloud_bin_0.ply")
    r = gmf.register(src, tgt)                 # FPFH matches, then the best shipped method
    r.transform                                # (4, 4) T_tgt_src: q = R p + t
    r = gmf.register(src, tgt, method="pointdsc",
                     src_image="cloud_bin_6.color.png", tgt_image="cloud_bin_0.color.png")

``gmf.register`` gives the transform ``gmf register`` gives on the same inputs. Errors are
``gmf.Error`` (``gmf.InvalidArgument`` and ``gmf.FormatError`` are also ``ValueError``,
``gmf.IoError`` an ``OSError``), with the library's one-line message. Long calls release the GIL.
"""
from ._gmf import (  # noqa: F401
    Error,
    FormatError,
    InvalidArgument,
    IoError,
    PointCloud,
    Registration,
    __version__,
    fpfh,
    inlier_labels,
    inlier_scores,
    match,
    methods,
    models,
    models_dir,
    read_image,
    read_point_cloud,
    read_pose,
    register,
    rotation_error_deg,
    translation_error,
    with_torch,
    write_point_cloud,
)

__all__ = [name for name in dir() if not name.startswith("_")]
