// SPDX-License-Identifier: MIT
// Loading whole RGB-D frames (images + pose); the text parsers are in rgbd.cpp.
#include <algorithm>
#include <system_error>

#include "gmf/core/error.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/rgbd.hpp"

namespace gmf::io {

namespace {

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

bool exists_file(const std::filesystem::path& p) {
    std::error_code ec;
    return std::filesystem::is_regular_file(p, ec);
}

// The frame index of "frame-<digits>.depth.png", or -1.
int depth_file_index(const std::string& file) {
    const std::string prefix = "frame-";
    const std::string suffix = ".depth.png";
    if (file.size() <= prefix.size() + suffix.size() || file.compare(0, prefix.size(), prefix) ||
        file.compare(file.size() - suffix.size(), suffix.size(), suffix)) {
        return -1;
    }
    const std::string digits =
        file.substr(prefix.size(), file.size() - prefix.size() - suffix.size());
    if (digits.size() > 9 ||
        !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        return -1;
    }
    return std::stoi(digits);
}

}  // namespace

std::vector<int> list_frames(const std::filesystem::path& dir) {
    std::error_code ec;
    std::filesystem::directory_iterator it(dir, ec);
    if (ec) throw IoError(dir.string() + ": cannot list directory (" + ec.message() + ")");
    std::vector<int> out;
    for (const auto& entry : it) {
        const int index = depth_file_index(entry.path().filename().string());
        if (index < 0) continue;
        const std::string stem = frame_stem(index);
        // A different zero padding (frame-42.depth.png) is not this layout's file.
        if (entry.path().filename().string() != stem + ".depth.png") continue;
        const bool color =
            exists_file(dir / (stem + ".color.png")) || exists_file(dir / (stem + ".color.jpg"));
        if (color && exists_file(dir / (stem + ".pose.txt"))) out.push_back(index);
    }
    std::sort(out.begin(), out.end());
    return out;
}

RgbdFrame read_rgbd_frame(const std::filesystem::path& dir, int index,
                          const RgbdFrameOptions& options) {
    options.validate();
    if (index < 0) throw InvalidArgument("read_rgbd_frame: frame index " + std::to_string(index));
    const std::string stem = frame_stem(index);
    std::filesystem::path color_path = dir / (stem + ".color.png");
    if (!exists_file(color_path)) color_path = dir / (stem + ".color.jpg");
    if (!exists_file(color_path)) {
        throw IoError((dir / (stem + ".color.png")).string() + ": missing (and no " +
                      color_path.filename().string() + " either)");
    }
    const std::filesystem::path depth_path = dir / (stem + ".depth.png");
    RgbdFrame frame;
    frame.index = index;
    frame.color = read_color_image(color_path);
    frame.depth = read_depth_png(depth_path, options.depth_scale);
    if (frame.color.width != frame.depth.width || frame.color.height != frame.depth.height) {
        throw FormatError(depth_path.string() + " is " +
                          size_text(frame.depth.width, frame.depth.height) + " but " +
                          color_path.string() + " is " +
                          size_text(frame.color.width, frame.color.height) +
                          ": depth and colour must have the same size");
    }
    if (options.max_depth > 0.0) {
        for (float& d : frame.depth.data) {
            if (d > options.max_depth) d = 0.0f;
        }
    }
    frame.pose_cam_to_world = read_pose(dir / (stem + ".pose.txt"));
    return frame;
}

}  // namespace gmf::io
