// SPDX-License-Identifier: MIT
// An interactive 3-D view of a registered pair for the HTML reports: the target cloud and the
// source cloud placed by one of several poses (the ground truth, each method's estimate), switched
// by buttons, orbited with the mouse. Drawn by point_viewer.js on WebGL, embedded in the report,
// so the file still opens offline and fetches nothing. HtmlReport::viewer adds one to a report.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "gmf/core/point_cloud.hpp"
#include "gmf/evaluation/correspondence_render.hpp"

namespace gmf::evaluation {

// A placement of the source cloud in the target's frame, and the line the view shows with it
// (e.g. "pointdsc: RE 1.2°, TE 3.4 cm, success").
struct ViewerPose {
    std::string name;  // the button's label
    Eigen::Matrix4d T_tgt_src = Eigen::Matrix4d::Identity();
    std::string note;
};

struct PointViewerOptions {
    // Per cloud; above it an even stride keeps this many (4 bytes a coordinate, base64: ~16 bytes
    // a point in the file).
    std::size_t max_points = 20000;
    int height_px = 480;     // of the canvas, in [120, 4000]; it is as wide as the page
    double point_size = 2.0;  // [px], in [1, 16]
    Rgb source_color = {235, 150, 30};
    Rgb target_color = {40, 110, 220};
    void validate() const;
};

// The viewer's HTML: a <div class="gmf-viewer"> holding its canvas, one button per pose and its
// data as JSON (each cloud as base64 little-endian float32 xyz in its own frame, the view centred
// on both clouds' bounding box under the first pose). Non-finite points are left out. InvalidArgument for a cloud
// with no finite point, no pose, a non-finite pose or bad options. `id` must be unique in the page
// and made of [A-Za-z0-9_-].
std::string point_viewer_html(const PointCloud& source, const PointCloud& target,
                              const std::vector<ViewerPose>& poses, const std::string& id,
                              const PointViewerOptions& options = {});

// The scripts a report embeds (the .js files beside this header, compiled in by CMake).
const std::string& point_viewer_script();
const std::string& report_check_script();

}  // namespace gmf::evaluation
