// SPDX-License-Identifier: MIT
// FPFH keypoints and descriptor matching: the first two stages of gmf.register, for users who
// want the correspondences themselves (or to feed their own).
#include <pybind11/stl.h>

#include <optional>

#include "arrays.hpp"
#include "gmf/core/error.hpp"
#include "gmf/correspondence/matching.hpp"
#include "gmf/geometry/fpfh.hpp"

namespace gmf::python {

namespace {

geometry::Keypoints keypoints_from_arrays(const py::handle& points, const py::handle& features,
                                          const char* side) {
    geometry::Keypoints k;
    const std::string points_name = std::string(side) + "_keypoints";
    const std::string features_name = std::string(side) + "_features";
    k.cloud.points = vectors_from_array(points, points_name.c_str());
    const auto f = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(features);
    if (!f || f.ndim() != 2 || f.shape(0) != py::ssize_t(k.cloud.size()) ||
        f.shape(1) != geometry::kFPFHDim) {
        throw InvalidArgument(features_name + ": expected shape (" +
                              std::to_string(k.cloud.size()) + ", " +
                              std::to_string(geometry::kFPFHDim) + ") float descriptors");
    }
    k.features = Eigen::Map<const geometry::Descriptors>(f.data(), f.shape(0), f.shape(1));
    return k;
}

}  // namespace

void bind_features(py::module_& m) {
    m.def(
        "fpfh",
        [](const py::object& cloud, double voxel, std::optional<double> normal_radius,
           std::optional<double> feature_radius) {
            geometry::FPFHOptions o;  // the gmf register defaults: 5 cm, radii 10 / 25 cm
            o.voxel_size = voxel;
            if (normal_radius) o.normal_radius = *normal_radius;
            if (feature_radius) o.feature_radius = *feature_radius;
            o.validate();
            const PointCloud c = cloud_from_object(cloud, "cloud");
            geometry::Keypoints k;
            {
                py::gil_scoped_release unlocked;
                k = geometry::fpfh_keypoints(c, o);
            }
            py::array_t<float> f({py::ssize_t(k.features.rows()), py::ssize_t(k.features.cols())});
            std::copy(k.features.data(), k.features.data() + k.features.size(), f.mutable_data());
            return py::make_tuple(array_from_vectors(k.cloud.points), f);
        },
        py::arg("cloud"), py::arg("voxel") = 0.05, py::arg("normal_radius") = py::none(),
        py::arg("feature_radius") = py::none(),
        "Voxel-downsamples a cloud (gmf.PointCloud or (N, 3) array), estimates normals and "
        "computes FPFH: returns (keypoints (M, 3) float64, features (M, 33) float32). Radii "
        "default to gmf register's: 0.10 and 0.25 m.");
    m.def(
        "match",
        [](const py::object& src_keypoints, const py::object& src_features,
           const py::object& tgt_keypoints, const py::object& tgt_features, bool mutual) {
            const auto src = keypoints_from_arrays(src_keypoints, src_features, "src");
            const auto tgt = keypoints_from_arrays(tgt_keypoints, tgt_features, "tgt");
            Correspondences c;
            {
                py::gil_scoped_release unlocked;
                c = correspondence::match_descriptors(src, tgt, {mutual});
            }
            py::array_t<std::int64_t> pairs({py::ssize_t(c.size()), py::ssize_t(2)});
            auto w = pairs.mutable_unchecked<2>();
            for (std::size_t i = 0; i < c.size(); ++i) {
                w(i, 0) = c.src_index[i];
                w(i, 1) = c.tgt_index[i];
            }
            return pairs;
        },
        py::arg("src_keypoints"), py::arg("src_features"), py::arg("tgt_keypoints"),
        py::arg("tgt_features"), py::arg("mutual") = false,
        "Nearest neighbour of every source descriptor among the target's: (K, 2) int64 rows "
        "(source index, target index); mutual keeps only pairs that are each other's nearest.");
}

}  // namespace gmf::python
