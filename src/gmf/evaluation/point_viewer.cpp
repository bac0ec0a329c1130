// SPDX-License-Identifier: MIT
#include "gmf/evaluation/point_viewer.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

#include "gmf/core/error.hpp"
#include "gmf/evaluation/html_report.hpp"
#include "gmf/evaluation/plots.hpp"

namespace gmf::evaluation {

namespace {

// Little-endian float32 xyz of an even stride of at most max_points finite points.
std::string packed_points(const PointCloud& cloud, std::size_t max_points, const char* what) {
    std::vector<const Eigen::Vector3d*> finite;
    finite.reserve(cloud.size());
    for (const auto& p : cloud.points) {
        if (p.allFinite()) finite.push_back(&p);
    }
    if (finite.empty()) {
        throw InvalidArgument(std::string("point_viewer_html: the ") + what +
                              " cloud has no finite point");
    }
    const std::size_t n = std::min(max_points, finite.size());
    std::string bytes(n * 3 * sizeof(float), '\0');
    for (std::size_t k = 0; k < n; ++k) {
        const Eigen::Vector3d& p = *finite[k * finite.size() / n];
        for (int d = 0; d < 3; ++d) {
            const float v = float(p[d]);
            std::uint32_t bits;
            std::memcpy(&bits, &v, sizeof bits);
            for (int b = 0; b < 4; ++b) bytes[(k * 3 + std::size_t(d)) * 4 + std::size_t(b)] = char(bits >> (8 * b));
        }
    }
    return base64_encode(bytes);
}

nlohmann::json colour(const Rgb& c) { return {c[0] / 255.0, c[1] / 255.0, c[2] / 255.0}; }

}  // namespace

void PointViewerOptions::validate() const {
    require(max_points >= 1, "PointViewerOptions.max_points = ", max_points, ": must be >= 1");
    require(height_px >= 120 && height_px <= 4000, "PointViewerOptions.height_px = ", height_px,
            ": must be in [120, 4000]");
    require(point_size >= 1 && point_size <= 16, "PointViewerOptions.point_size = ", point_size,
            ": must be in [1, 16]");
}

std::string point_viewer_html(const PointCloud& source, const PointCloud& target,
                              const std::vector<ViewerPose>& poses, const std::string& id,
                              const PointViewerOptions& o) {
    o.validate();
    require(!id.empty() && std::all_of(id.begin(), id.end(),
                                       [](char c) {
                                           return std::isalnum(static_cast<unsigned char>(c)) ||
                                                  c == '_' || c == '-';
                                       }),
            "point_viewer_html: id '", id, "' must be a non-empty [A-Za-z0-9_-] name");
    require(!poses.empty(), "point_viewer_html: no pose to show the source at");
    // The view frames both clouds as the first pose places them.
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
    const Eigen::Matrix3d R = poses.front().T_tgt_src.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = poses.front().T_tgt_src.topRightCorner<3, 1>();
    for (const auto* cloud : {&target, &source}) {
        for (const auto& p : cloud->points) {
            if (!p.allFinite()) continue;
            const Eigen::Vector3d q = cloud == &target ? p : Eigen::Vector3d(R * p + t);
            lo = lo.cwiseMin(q);
            hi = hi.cwiseMax(q);
        }
    }
    nlohmann::json j;
    j["source"] = {{"xyz", packed_points(source, o.max_points, "source")},
                   {"color", colour(o.source_color)}};
    j["target"] = {{"xyz", packed_points(target, o.max_points, "target")},
                   {"color", colour(o.target_color)}};
    const Eigen::Vector3d centre = (lo + hi) / 2;
    j["centre"] = {centre.x(), centre.y(), centre.z()};
    j["radius"] = (hi - lo).norm() / 2;
    j["point_size"] = o.point_size;
    j["poses"] = nlohmann::json::array();
    for (const auto& pose : poses) {
        require(pose.T_tgt_src.allFinite(), "point_viewer_html: pose '", pose.name,
                "' is not finite");
        std::vector<double> m;
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) m.push_back(pose.T_tgt_src(r, c));
        j["poses"].push_back({{"name", pose.name}, {"T_tgt_src", m}, {"note", pose.note}});
    }
    // Inside <script> only "</" can end the element early, and a report holds no "://" at all
    // (html_report.hpp): both get JSON's "\/" escape, which parses back to the same text.
    std::string data = j.dump();
    for (auto p = data.find('/'); p != std::string::npos; p = data.find('/', p + 2)) {
        data.replace(p, 1, "\\/");
    }
    std::string h = "<div class=\"gmf-viewer\" id=\"" + id + "\">\n<div class=\"gmf-viewer-bar\">";
    for (std::size_t k = 0; k < poses.size(); ++k) {
        h += "<button type=\"button\" data-pose=\"" + std::to_string(k) + "\">" +
             escape_xml(poses[k].name) + "</button>";
    }
    h += "</div>\n<canvas style=\"width:100%;height:" + std::to_string(o.height_px) +
         "px\" width=\"960\" height=\"" + std::to_string(o.height_px) +
         "\"></canvas>\n<p class=\"gmf-viewer-status\"></p>\n<script type=\"application/json\">" +
         data + "</script>\n</div>\n";
    return h;
}

}  // namespace gmf::evaluation
