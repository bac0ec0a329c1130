// SPDX-License-Identifier: MIT
// The protocol's per-pair metrics (docs/paper.md §6): rotation and translation errors, inlier
// precision / recall / F1, ground-truth inlier labels.
#include "arrays.hpp"
#include "gmf/core/correspondences.hpp"
#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/evaluation/metrics.hpp"

namespace gmf::python {

void bind_metrics(py::module_& m) {
    m.def(
        "rotation_error_deg",
        [](const py::object& T, const py::object& T_gt) {
            const Eigen::Matrix4d a = matrix4_from_array(T, "T"), b = matrix4_from_array(T_gt, "T_gt");
            return evaluation::rotation_error_deg(a.topLeftCorner<3, 3>(), b.topLeftCorner<3, 3>());
        },
        py::arg("T"), py::arg("T_gt"), "RE of two 4x4 transforms, in degrees.");
    m.def(
        "translation_error",
        [](const py::object& T, const py::object& T_gt) {
            const Eigen::Matrix4d a = matrix4_from_array(T, "T"), b = matrix4_from_array(T_gt, "T_gt");
            return evaluation::translation_error_m(a.topRightCorner<3, 1>(), b.topRightCorner<3, 1>());
        },
        py::arg("T"), py::arg("T_gt"), "TE of two 4x4 transforms, in metres.");
    m.def(
        "inlier_labels",
        [](const py::object& src_points, const py::object& tgt_points, const py::object& T_gt,
           double threshold) {
            Correspondences c;
            c.src = vectors_from_array(src_points, "src_points");
            c.tgt = vectors_from_array(tgt_points, "tgt_points");
            validate_correspondences(c, "correspondences");
            return array_from_mask(
                correspondence::inlier_labels(c, matrix4_from_array(T_gt, "T_gt"), threshold));
        },
        py::arg("src_points"), py::arg("tgt_points"), py::arg("T_gt"), py::arg("threshold") = 0.10,
        "True where ||T_gt p - q|| < threshold (metres): the ground-truth inliers.");
    m.def(
        "inlier_scores",
        [](const py::object& predicted, const py::object& labels) {
            const auto p = mask_from_array(predicted, "predicted");
            const auto l = mask_from_array(labels, "labels");
            if (p.size() != l.size()) {
                throw InvalidArgument("predicted has " + std::to_string(p.size()) +
                                      " entries, labels " + std::to_string(l.size()));
            }
            const auto s = evaluation::inlier_scores(p, l);
            py::dict d;
            d["precision"] = s.precision;
            d["recall"] = s.recall;
            d["f1"] = s.f1;
            d["predicted"] = s.predicted;
            d["true_inliers"] = s.true_inliers;
            return d;
        },
        py::arg("predicted"), py::arg("labels"),
        "Inlier precision, recall and F1 (PointDSC's conventions), as a dict.");
}

}  // namespace gmf::python
