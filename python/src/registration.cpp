// SPDX-License-Identifier: MIT
// gmf.register: what `gmf register` does (apps/gmf/cmd_register.cpp), with arrays in and out.
// The same defaults, the same automatic method, the same shipped models and the same final
// selection, so that the two give the same transform on the same inputs
// (python/tests/test_gmf.py checks it against the command).
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <chrono>
#include <optional>

#include "arrays.hpp"
#include "gmf/core/error.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/rgbd.hpp"
#include "gmf/pipeline/method_choice.hpp"
#include "gmf/pipeline/register_pair.hpp"
#include "gmf/pipeline/shipped_models.hpp"
#include "gmf/version.hpp"
#if GMF_WITH_TORCH
#include "gmf/pipeline/learned_estimator.hpp"
#endif

namespace gmf::python {

std::vector<std::filesystem::path> installed_models_dirs();  // models.cpp

namespace {

struct Registration {
    py::object transform, inliers, src_points, tgt_points, src_indices, tgt_indices;
    std::size_t num_inliers = 0;
    bool valid = false;
    std::string reason, method, method_choice, selected, weights;
    bool safeguard = false;
    bool free_space_changed = false;  // free-space verification replaced the method's estimate
    py::dict time_ms;
};

std::vector<std::string> learned_names() {
#if GMF_WITH_TORCH
    return pipeline::learned_method_names();
#else
    return {};
#endif
}

ColorImage image_from_object(const py::object& o, const char* name, std::string* file) {
    if (py::isinstance<py::str>(o) || py::hasattr(o, "__fspath__")) {
        *file = py::str(py::module_::import("os").attr("fspath")(o));
        return io::read_color_view(*file);
    }
    return image_from_array(o, name);
}

// The learned method's estimator, as `gmf register` binds it (apps/gmf/learned_methods_torch.cpp).
void bind_learned(pipeline::RegisterOptions& options, const std::string& weights_arg,
                  const std::string& gmf, const std::string& selection, int threads,
                  const std::string& device, std::string* weights_used, bool* safeguard) {
    const auto learned = learned_names();
    if (std::find(learned.begin(), learned.end(), options.method) == learned.end()) {
        if (!weights_arg.empty()) {
            throw InvalidArgument("weights=" + weights_arg + ": method '" + options.method +
                                  "' takes no weights" +
                                  (learned.empty() ? " (this gmf was built without LibTorch)" : ""));
        }
        if (gmf == "on") {
            throw InvalidArgument("gmf='on': method '" + options.method +
                                  "' is classical and fuses no images");
        }
        if (selection != "auto") {
            throw InvalidArgument("selection='" + selection + "': method '" + options.method +
                                  "' is classical");
        }
        return;
    }
#if GMF_WITH_TORCH
    std::string weights = weights_arg;
    if (weights.empty()) {
        const auto dir = pipeline::shipped_models_dir(installed_models_dirs());
        weights = pipeline::shipped_model(dir, options.method, gmf == "on").string();
        if (weights.empty()) {
            throw InvalidArgument("method='" + options.method + "'" + (gmf == "on" ? ", gmf='on'" : "") +
                                  ": no model of this kind ships with gmf; pass weights=PATH");
        }
    }
    pipeline::LearnedEstimatorOptions lo = pipeline::learned_estimator_options(
        options.method, weights, options.ransac, options.seed,
        gmf == "auto" ? std::nullopt : std::optional<bool>(gmf == "on"));
    // As `gmf register`: the safeguarded selection unless asked for the paper's pure form.
    lo.safeguard = selection == "auto" ? true : selection == "safeguard";
    lo.device = device;
    lo.threads = threads;
    options.estimator = pipeline::make_learned_estimator(lo);
    *weights_used = weights;
    *safeguard = *lo.safeguard;
#else
    (void)gmf, (void)selection, (void)threads, (void)device, (void)weights_used, (void)safeguard;
#endif
}

Registration register_pair(const py::object& src_object, const py::object& tgt_object,
                           std::string method, const py::object& src_image,
                           const py::object& tgt_image, const std::string& weights,
                           const std::string& gmf, const std::string& selection,
                           const std::string& preset, std::optional<double> voxel,
                           std::optional<double> normal_radius,
                           std::optional<double> feature_radius, std::optional<bool> mutual,
                           std::size_t max_correspondences, std::uint64_t seed, int iterations,
                           double confidence, std::optional<double> inlier_threshold, bool icp,
                           std::optional<bool> free_space, int threads,
                           const std::string& device, const py::object& correspondences,
                           const py::object& src_intrinsics, const py::object& tgt_intrinsics) {
    if (gmf != "auto" && gmf != "on" && gmf != "off")
        throw InvalidArgument("gmf='" + gmf + "': expected 'auto', 'on' or 'off'");
    if (selection != "auto" && selection != "pure" && selection != "safeguard")
        throw InvalidArgument("selection='" + selection + "': expected 'auto', 'pure' or 'safeguard'");
    if (preset != "3dmatch" && preset != "kitti")
        throw InvalidArgument("preset='" + preset + "': expected '3dmatch' or 'kitti'");
    // The sensor's settings, then the arguments given (as `gmf register --preset`).
    pipeline::RegisterOptions options =
        pipeline::RegisterOptions::for_dataset(preset == "kitti" ? "KITTI" : "3DMatch");
    if (voxel) options.fpfh.voxel_size = *voxel;
    if (normal_radius) options.fpfh.normal_radius = *normal_radius;
    if (feature_radius) options.fpfh.feature_radius = *feature_radius;
    if (inlier_threshold) options.ransac.inlier_threshold = *inlier_threshold;
    // As `gmf register --preset`: mutual matches for RGB-D fragments, plain NN for KITTI.
    options.match.mutual = mutual.value_or(preset == "3dmatch");
    options.max_correspondences = max_correspondences;
    options.seed = seed;
    options.ransac.max_iterations = iterations;
    options.ransac.confidence = confidence;
    options.icp = icp;
    // As `gmf register`: free-space verification for RGB-D fragments; given correspondences come
    // without clouds, so there it cannot run.
    options.free_space.enabled =
        correspondences.is_none() && free_space.value_or(preset == "3dmatch" && selection != "pure");
    if (free_space.value_or(false) && !correspondences.is_none()) {
        throw InvalidArgument("free_space=True: needs the clouds, and correspondences= replaces them");
    }

    Registration out;
    const bool images_given = !src_image.is_none() && !tgt_image.is_none();
    if (method == "auto") {
        const pipeline::AutoMethod chosen = pipeline::auto_method(images_given);
        method = chosen.method;
        out.method_choice = chosen.reason;
    }
    options.method = method;
    bind_learned(options, weights, gmf, selection, threads, device, &out.weights, &out.safeguard);
    options.validate();

    PairViews views;
    if (!src_image.is_none()) views.src_image = image_from_object(src_image, "src_image", &views.src_name);
    if (!tgt_image.is_none()) views.tgt_image = image_from_object(tgt_image, "tgt_image", &views.tgt_name);
    const auto camera = [](const py::object& k, const ColorImage& im, const char* side) {
        if (im.empty()) {
            throw InvalidArgument(std::string(side) + "_intrinsics: needs " + side +
                                  "_image (K is that image's camera)");
        }
        const std::string path = py::str(py::module_::import("os").attr("fspath")(k));
        return ViewCamera{io::read_intrinsics(path, im.width, im.height)};
    };
    if (!src_intrinsics.is_none()) views.src_camera = camera(src_intrinsics, views.src_image, "src");
    if (!tgt_intrinsics.is_none()) views.tgt_camera = camera(tgt_intrinsics, views.tgt_image, "tgt");
    if ((!src_image.is_none() || !tgt_image.is_none()) && !options.estimator.needs_images) {
        const std::string msg = "gmf.register: method '" + method + "'" +
                                (out.method_choice.empty() ? "" : " (auto)") +
                                " does not read images; src_image/tgt_image only checked";
        if (PyErr_WarnEx(PyExc_UserWarning, msg.c_str(), 1) != 0) throw py::error_already_set();
    }
    if (options.estimator.needs_images && !views.has_images()) {
        throw InvalidArgument("method '" + method +
                              "': this model was trained with GMF and fuses the two views; pass "
                              "src_image and tgt_image");
    }

    pipeline::PairRegistration reg;
    const auto t0 = std::chrono::steady_clock::now();
    if (!correspondences.is_none()) {
        const auto rows = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(correspondences);
        if (!rows || rows.ndim() != 2 || rows.shape(1) != 6)
            throw InvalidArgument("correspondences: expected an (K, 6) array of xs ys zs xt yt zt");
        const auto r = rows.unchecked<2>();
        for (py::ssize_t i = 0; i < rows.shape(0); ++i) {
            reg.correspondences.src.emplace_back(r(i, 0), r(i, 1), r(i, 2));
            reg.correspondences.tgt.emplace_back(r(i, 3), r(i, 4), r(i, 5));
        }
        validate_correspondences(reg.correspondences, "correspondences");
        if (reg.correspondences.size() < 3)
            throw InvalidArgument("correspondences: " + std::to_string(reg.correspondences.size()) +
                                  " rows; a rigid transform needs at least 3");
        py::gil_scoped_release unlocked;
        reg.result = pipeline::estimate_transform(reg.correspondences, options, views);
    } else {
        const PointCloud src = cloud_from_object(src_object, "src");
        const PointCloud tgt = cloud_from_object(tgt_object, "tgt");
        if (src.empty() || tgt.empty()) throw InvalidArgument("src/tgt: a cloud has no points");
        py::gil_scoped_release unlocked;
        reg = pipeline::register_clouds(src, tgt, options, views);
    }
    const double total_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

    const auto& r = reg.result;
    out.transform = array_from_matrix(r.T_tgt_src);
    out.inliers = array_from_mask(r.inlier_mask);
    out.src_points = array_from_vectors(reg.correspondences.src);
    out.tgt_points = array_from_vectors(reg.correspondences.tgt);
    const auto indices = [](const std::vector<std::int64_t>& v) {
        py::array_t<std::int64_t> a(static_cast<py::ssize_t>(v.size()));
        std::copy(v.begin(), v.end(), a.mutable_data());
        return a;
    };
    out.src_indices = indices(reg.correspondences.src_index);
    out.tgt_indices = indices(reg.correspondences.tgt_index);
    out.num_inliers = r.num_inliers;
    out.valid = r.valid;
    out.reason = r.reason;
    out.method = method;
    out.selected = r.selected;
    out.free_space_changed = reg.free_space.changed;
    out.time_ms["descriptors"] = reg.descriptor_ms;
    out.time_ms["matching"] = reg.matching_ms;
    out.time_ms["estimation"] = reg.estimation_ms;
    out.time_ms["total"] = total_ms;
    return out;
}

}  // namespace

void bind_registration(py::module_& m) {
    py::class_<Registration>(m, "Registration", "The result of gmf.register.")
        .def_readonly("transform", &Registration::transform,
                      "(4, 4) T_tgt_src: maps source points into the target's frame (q = R p + t)")
        .def_readonly("inliers", &Registration::inliers,
                      "(K,) bool: the correspondences within the inlier threshold of the result")
        .def_readonly("src_points", &Registration::src_points, "(K, 3) correspondences' source points")
        .def_readonly("tgt_points", &Registration::tgt_points, "(K, 3) their target points")
        .def_readonly("src_indices", &Registration::src_indices,
                      "(K,) int64: source keypoint of each correspondence (empty for given ones)")
        .def_readonly("tgt_indices", &Registration::tgt_indices, "(K,) int64: target keypoint")
        .def_readonly("num_inliers", &Registration::num_inliers)
        .def_readonly("valid", &Registration::valid, "False when the estimator found no transform")
        .def_readonly("reason", &Registration::reason, "why valid is False")
        .def_readonly("method", &Registration::method, "the method that ran")
        .def_readonly("method_choice", &Registration::method_choice,
                      "why method='auto' chose it (empty otherwise)")
        .def_readonly("selected", &Registration::selected,
                      "a learned method's final selection: 'learned', 'ransac' or 'sc2pcr'")
        .def_readonly("weights", &Registration::weights, "a learned method's weights file")
        .def_readonly("safeguard", &Registration::safeguard, "whether the final selection ran")
        .def_readonly("free_space_changed", &Registration::free_space_changed,
                      "whether free-space verification replaced the method's estimate")
        .def_readonly("time_ms", &Registration::time_ms,
                      "dict: descriptors, matching, estimation, total [ms]")
        .def("__repr__", [](const Registration& r) {
            return "gmf.Registration(method='" + r.method + "', valid=" + (r.valid ? "True" : "False") +
                   ", inliers=" + std::to_string(r.num_inliers) + " of " +
                   std::to_string(py::len(r.inliers)) + ")";
        });
    m.def("register", &register_pair, py::arg("src"), py::arg("tgt"), py::kw_only(),
          py::arg("method") = "auto", py::arg("src_image") = py::none(),
          py::arg("tgt_image") = py::none(), py::arg("weights") = "", py::arg("gmf") = "auto",
          py::arg("selection") = "auto", py::arg("preset") = "3dmatch",
          py::arg("voxel") = py::none(), py::arg("normal_radius") = py::none(),
          py::arg("feature_radius") = py::none(), py::arg("mutual") = py::none(),
          py::arg("max_correspondences") = 0, py::arg("seed") = 0,
          py::arg("iterations") = 50000, py::arg("confidence") = 0.999,
          py::arg("inlier_threshold") = py::none(), py::arg("icp") = false,
          py::arg("free_space") = py::none(), py::arg("threads") = 0,
          py::arg("device") = "cpu", py::arg("correspondences") = py::none(),
          py::arg("src_intrinsics") = py::none(), py::arg("tgt_intrinsics") = py::none(),
          "Registers src onto tgt (gmf.PointCloud or (N, 3) arrays) as `gmf register` does: "
          "FPFH matches, then `method` ('auto': the best shipped method for the inputs given; "
          "'ransac', 'sc2pcr', 'fgr', 'svd', or a learned 'pointdsc', 'pointcn', '3dregnet', "
          "'dgr' with the shipped model unless weights=PATH). src_image/tgt_image: (H, W, 3) "
          "uint8 arrays or paths, fused by a GMF model. preset: '3dmatch' (RGB-D: 5 cm voxel, "
          "radii 10 / 25 cm, inlier threshold 10 cm) or 'kitti' (LiDAR: 30 cm, 60 cm / 1.5 m, "
          "60 cm); voxel, normal_radius, feature_radius and inlier_threshold override it. "
          "mutual: None = the preset's (mutual nearest neighbours for 3dmatch, measured best on "
          "real pairs; every nearest neighbour for kitti), True / False to choose. "
          "free_space: None = the preset's (on for 3dmatch: the estimate re-chosen among SC²-PCR's "
          "hypotheses by the clouds' free space, docs/sc2pcr.md; off for kitti). "
          "correspondences: an (K, 6) array to use instead of FPFH matches. Returns a "
          "gmf.Registration.");
    m.def(
        "methods",
        [] {
            std::vector<std::string> names = pipeline::method_names();
            for (const auto& n : learned_names()) names.push_back(n);
            return names;
        },
        "Every method name gmf.register accepts besides 'auto'.");
}

}  // namespace gmf::python
