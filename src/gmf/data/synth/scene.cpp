// SPDX-License-Identifier: MIT
#include "gmf/data/synth/scene.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/data/synth/furniture.hpp"

namespace gmf::data::synth {

namespace {

using V2 = Eigen::Vector2d;
using V3 = Eigen::Vector3d;

struct Rect {
    V2 lo, hi;
    bool overlaps(const Rect& o, double margin) const {
        return lo.x() < o.hi.x() + margin && o.lo.x() < hi.x() + margin &&
               lo.y() < o.hi.y() + margin && o.lo.y() < hi.y() + margin;
    }
};

struct Wall {
    V2 a, d, n;  // start, unit direction, unit inward normal
    double length;
};

class Builder {
   public:
    // Photos draw from a fork of their own (fork does not advance `r`), so the same seed gives
    // the same geometry and procedural paint with photos or without.
    Builder(const SceneOptions& o, Scene& s, Rng& r, const PhotoLibrary* photos)
        : opt_(o), scene_(s), rng_(r), photos_(photos), photo_rng_(r.fork(0x70686F746FULL)) {}

    void build() {
        shell();
        for (int k = 0, n = 1 + int(rng_.uniform(0, 2)); k < n; ++k) door();
        row_wall_.assign(walls_.size(), false);
        const int groups =
            opt_.repeated_groups_min +
            int(rng_.index(std::uint64_t(opt_.repeated_groups - opt_.repeated_groups_min + 1)));
        for (int g = 0; g < groups; ++g) repeated_row();
        for (std::size_t w = 0; w < walls_.size(); ++w) {
            if (!row_wall_[w]) fill_wall(walls_[w]);
        }
        const int free_objects = int(std::lround(opt_.clutter * rng_.uniform(1.0, 4.0)));
        for (int k = 0; k < free_objects; ++k) free_object();
        for (int k = 0, n = 2 + int(rng_.uniform(0, 5)); k < n; ++k) poster();
    }

   private:
    int add_material(SurfaceRole role) {
        Material m = random_material(role, rng_);
        if (photos_) apply_photo(role, *photos_, photo_rng_, m);
        scene_.materials.push_back(std::move(m));
        return int(scene_.materials.size()) - 1;
    }

    std::vector<int> palette() {
        std::vector<int> p(kSlotCount);
        p[0] = add_material(SurfaceRole::kFurniture);
        p[1] = rng_.uniform() < 0.5 ? p[0] : add_material(SurfaceRole::kFurniture);
        p[2] = add_material(SurfaceRole::kDetail);
        p[3] = rng_.uniform() < 0.5 ? p[0] : add_material(SurfaceRole::kDetail);
        p[4] = add_material(SurfaceRole::kPoster);
        return p;
    }

    void shell() {
        const double W = rng_.uniform(4.5, 8.0), D = rng_.uniform(4.0, 6.5);
        const double H = rng_.uniform(2.5, 3.1);
        scene_.ceiling = H;
        auto& o = scene_.outline;
        std::vector<Rect> floor;
        if (rng_.uniform() < 0.35) {
            // L shape: the corner (W, D) is cut out.
            const double nw = W * rng_.uniform(0.3, 0.45), nd = D * rng_.uniform(0.3, 0.45);
            o = {{0, 0}, {W, 0}, {W, D - nd}, {W - nw, D - nd}, {W - nw, D}, {0, D}};
            floor = {{{0, 0}, {W, D - nd}}, {{0, D - nd}, {W - nw, D}}};
            const Rect big = W * (D - nd) > (W - nw) * D ? floor[0] : Rect{{0, 0}, {W - nw, D}};
            scene_.centre = 0.5 * (big.lo + big.hi);
            main_ = big;
        } else {
            o = {{0, 0}, {W, 0}, {W, D}, {0, D}};
            floor = {{{0, 0}, {W, D}}};
            scene_.centre = {W / 2, D / 2};
            main_ = floor[0];
        }
        const V2 ext = main_.hi - main_.lo;
        scene_.camera_radius = std::clamp(0.15 * std::min(ext.x(), ext.y()), 0.2, 0.6);
        scene_.light = {scene_.centre.x(), scene_.centre.y(), H - 0.05};

        const int fm = add_material(SurfaceRole::kFloor), cm = add_material(SurfaceRole::kCeiling);
        for (const Rect& r : floor) {
            auto& mesh = scene_.mesh;
            mesh.add_quad({r.lo.x(), r.lo.y(), 0}, {r.hi.x(), r.lo.y(), 0}, {r.hi.x(), r.hi.y(), 0},
                          {r.lo.x(), r.hi.y(), 0}, fm);
            mesh.surfaces.back().origin.setZero();  // one continuous floor pattern
            mesh.add_quad({r.lo.x(), r.lo.y(), H}, {r.hi.x(), r.lo.y(), H}, {r.hi.x(), r.hi.y(), H},
                          {r.lo.x(), r.hi.y(), H}, cm);
        }
        const int wall_paint = add_material(SurfaceRole::kWall);
        const int base_paint = add_material(SurfaceRole::kDetail);
        const double base_h = rng_.uniform(0.05, 0.12), base_d = rng_.uniform(0.01, 0.02);
        for (std::size_t k = 0; k < o.size(); ++k) {
            const V2 a = o[k], b = o[(k + 1) % o.size()];
            Wall w{a, (b - a).normalized(), V2::Zero(), (b - a).norm()};
            w.n = {-w.d.y(), w.d.x()};
            walls_.push_back(w);
            const int paint = rng_.uniform() < 0.25 ? add_material(SurfaceRole::kWall) : wall_paint;
            scene_.mesh.add_quad({a.x(), a.y(), 0}, {b.x(), b.y(), 0}, {b.x(), b.y(), H},
                                 {a.x(), a.y(), H}, paint);
            if (base_h > 0.06) {
                FurnitureTemplate t;
                t.parts.push_back({{0, 0, 0}, {w.length, base_d, base_h}, Slot::kBody});
                place_furniture(t, wall_pose(w, 0.0), {base_paint, 0, 0, 0, 0}, scene_.mesh);
            }
        }
    }

    // Local furniture frame at position `t` along the wall: x along it, y into the room.
    Eigen::Isometry3d wall_pose(const Wall& w, double t) const {
        Eigen::Matrix3d R;
        R.col(0) << w.d, 0;
        R.col(1) << w.n, 0;
        R.col(2) = V3::UnitZ();
        Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
        pose.linear() = R;
        const V2 p = w.a + w.d * t + w.n * 0.003;
        pose.translation() << p, 0;
        return pose;
    }

    Rect footprint(const Eigen::Isometry3d& pose, const V3& size) const {
        Rect r{V2::Constant(1e9), V2::Constant(-1e9)};
        for (double x : {0.0, size.x()}) {
            for (double y : {0.0, size.y()}) {
                const V2 p = (pose * V3(x, y, 0)).head<2>();
                r.lo = r.lo.cwiseMin(p);
                r.hi = r.hi.cwiseMax(p);
            }
        }
        return r;
    }

    bool inside_room(const V2& p) const {
        bool in = false;  // even-odd rule
        const auto& o = scene_.outline;
        for (std::size_t i = 0, j = o.size() - 1; i < o.size(); j = i++) {
            if ((o[i].y() > p.y()) != (o[j].y() > p.y()) &&
                p.x() <
                    (o[j].x() - o[i].x()) * (p.y() - o[i].y()) / (o[j].y() - o[i].y()) + o[i].x())
                in = !in;
        }
        return in;
    }

    // Inside the room (the four corners suffice for an L-shaped room), clear of every placed
    // footprint and of the camera's disc.
    bool is_free(const Rect& r) const {
        for (const V2& c : {r.lo, r.hi, V2(r.lo.x(), r.hi.y()), V2(r.hi.x(), r.lo.y())}) {
            if (!inside_room(c)) return false;
        }
        for (const Rect& o : occupied_) {
            if (r.overlaps(o, 0.005)) return false;
        }
        const V2 nearest = scene_.centre.cwiseMax(r.lo).cwiseMin(r.hi);
        return (nearest - scene_.centre).norm() > scene_.camera_radius + opt_.free_radius;
    }

    void door() {
        const Wall& w = walls_[rng_.index(walls_.size())];
        const double width = rng_.uniform(0.8, 0.95), height = rng_.uniform(1.95, 2.1);
        if (w.length < width + 0.4) return;
        const double t = rng_.uniform(0.15, w.length - width - 0.15);
        const Eigen::Isometry3d pose = wall_pose(w, t);
        const Rect keep = footprint(pose, {width, 0.7, 0});
        if (!is_free(keep)) return;
        occupied_.push_back(keep);
        FurnitureTemplate f;
        const double fr = rng_.uniform(0.04, 0.08), proud = rng_.uniform(0.01, 0.03);
        f.parts.push_back({{-fr, 0, 0}, {0, proud, height + fr}, Slot::kBody});
        f.parts.push_back({{width, 0, 0}, {width + fr, proud, height + fr}, Slot::kBody});
        f.parts.push_back({{0, 0, height}, {width, proud, height + fr}, Slot::kBody});
        f.parts.push_back({{0, 0, 0}, {width, 0.01, height}, Slot::kFront});
        f.parts.push_back({{width - 0.12, 0.01, 1.0}, {width - 0.06, 0.06, 1.03}, Slot::kDetail});
        place_furniture(f, pose, palette(), scene_.mesh);
    }

    FurnitureKind wall_kind() {
        static const FurnitureKind kinds[] = {FurnitureKind::kCabinet, FurnitureKind::kShelf,
                                              FurnitureKind::kDesk,    FurnitureKind::kSofa,
                                              FurnitureKind::kBoxes,   FurnitureKind::kTable,
                                              FurnitureKind::kPillar,  FurnitureKind::kChair};
        static const double weights[] = {0.24, 0.22, 0.12, 0.08, 0.2, 0.05, 0.04, 0.05};
        double r = rng_.uniform();
        for (int k = 0; k < 8; ++k) {
            if ((r -= weights[k]) < 0) return kinds[k];
        }
        return FurnitureKind::kBoxes;
    }

    void add_instance(int group, const Eigen::Isometry3d& pose, const FurnitureTemplate& t) {
        const Eigen::AlignedBox3d box = part_bounds(t);
        RepeatedInstance inst;
        inst.group = group;
        inst.pose = pose * Eigen::Translation3d(box.center());
        inst.half = 0.5 * box.sizes();
        scene_.repeated.push_back(inst);
    }

    // Up to repeated_max copies of one template side by side along a wall (as many as the wall
    // takes, at least repeated_min, else down to two), each with its own paint. The row's wall
    // gets no other furniture: a kitchen run or a library wall, where the copies are most of what
    // a camera facing it sees, so that geometry alone cannot tell which copy it looks at.
    void repeated_row() {
        const double pick = rng_.uniform();
        const FurnitureKind kind = pick < 0.45   ? FurnitureKind::kCabinet
                                   : pick < 0.85 ? FurnitureKind::kShelf
                                                 : FurnitureKind::kDesk;
        const FurnitureTemplate t = make_furniture(kind, scene_.ceiling, rng_);
        const double gap = rng_.uniform() < 0.6 ? 0.01 : rng_.uniform(0.05, 0.3);
        const double pitch = t.size.x() + gap;
        for (int need = opt_.repeated_min; need >= 2; --need) {
            for (int attempt = 0; attempt < 12; ++attempt) {
                const std::size_t wi = rng_.index(walls_.size());
                const Wall& w = walls_[wi];
                const int fit = int((w.length - 0.2 + gap) / pitch);
                if (fit < need) continue;
                const int n = std::min(fit, opt_.repeated_max);
                const double total = n * pitch - gap;
                const double t0 = rng_.uniform(0.1, w.length - total - 0.1);
                std::vector<Rect> rects;
                for (int k = 0; k < n; ++k) {
                    rects.push_back(footprint(wall_pose(w, t0 + k * pitch), t.size));
                }
                if (!std::all_of(rects.begin(), rects.end(),
                                 [&](const Rect& r) { return is_free(r); }))
                    continue;
                const int group = next_group_++;
                for (int k = 0; k < n; ++k) {
                    const Eigen::Isometry3d pose = wall_pose(w, t0 + k * pitch);
                    place_furniture(t, pose, palette(), scene_.mesh);
                    occupied_.push_back(rects[k]);
                    add_instance(group, pose, t);
                }
                row_wall_[wi] = true;
                return;
            }
        }
    }

    // Walls differ in how much stands against them (some stay bare, as in real rooms): the fill
    // probability is clutter * U(0.2, 1.8) * 0.75, capped at 0.95.
    void fill_wall(const Wall& w) {
        const double fill = std::min(0.95, 0.75 * opt_.clutter * rng_.uniform(0.2, 1.8));
        double t = rng_.uniform(0.02, 0.5);
        while (t < w.length - 0.3) {
            if (rng_.uniform() >= fill) {
                t += rng_.uniform(0.2, 1.0);
                continue;
            }
            const FurnitureTemplate f = make_furniture(wall_kind(), scene_.ceiling, rng_);
            const Eigen::Isometry3d pose = wall_pose(w, t);
            const Rect r = footprint(pose, f.size);
            if (t + f.size.x() < w.length - 0.01 && is_free(r)) {
                place_furniture(f, pose, palette(), scene_.mesh);
                occupied_.push_back(r);
                t += f.size.x() + rng_.uniform(0.0, 0.4) / opt_.clutter;
            } else {
                t += 0.2;
            }
        }
    }

    bool place_free(const FurnitureTemplate& f, const V2& at, double yaw,
                    const std::vector<int>& pal, Eigen::Isometry3d* placed = nullptr) {
        const Eigen::Isometry3d pose =
            Eigen::Translation3d(at.x(), at.y(), 0) * Eigen::AngleAxisd(yaw, V3::UnitZ()) *
            Eigen::Translation3d(-0.5 * f.size.x(), -0.5 * f.size.y(), 0);
        const Rect r = footprint(pose, f.size);
        if (!is_free(r)) return false;
        place_furniture(f, pose, pal, scene_.mesh);
        occupied_.push_back(r);
        if (placed) *placed = pose;
        return true;
    }

    void free_object() {
        const double pick = rng_.uniform();
        const FurnitureKind kind = pick < 0.4    ? FurnitureKind::kTable
                                   : pick < 0.55 ? FurnitureKind::kPillar
                                   : pick < 0.8  ? FurnitureKind::kBoxes
                                   : pick < 0.9  ? FurnitureKind::kSofa
                                                 : FurnitureKind::kChair;
        const FurnitureTemplate f = make_furniture(kind, scene_.ceiling, rng_);
        const V2 lo = main_.lo, hi = main_.hi;
        for (int attempt = 0; attempt < 20; ++attempt) {
            const V2 at(rng_.uniform(lo.x(), hi.x()), rng_.uniform(lo.y(), hi.y()));
            const double yaw = rng_.uniform() < 0.6 ? 1.5707963 * double(rng_.index(4))
                                                    : rng_.uniform(0, 6.2831853);
            if (!place_free(f, at, yaw, palette())) continue;
            if (kind == FurnitureKind::kTable) chairs_around(f, at, yaw);
            return;
        }
    }

    // Identical chairs around a table, facing it, each painted its own way: a second kind of
    // repeated group (copies related by rotations rather than a shift).
    void chairs_around(const FurnitureTemplate& table, const V2& at, double yaw) {
        const FurnitureTemplate c = make_furniture(FurnitureKind::kChair, scene_.ceiling, rng_);
        const V2 ax(std::cos(yaw), std::sin(yaw)), ay(-ax.y(), ax.x());
        const double off_y = 0.5 * table.size.y() + 0.15, off_x = 0.5 * table.size.x() + 0.15;
        const struct {
            V2 offset;
            double yaw;
        } seats[] = {{ay * off_y, yaw},
                     {-ay * off_y, yaw + 3.14159265},
                     {ax * off_x, yaw - 1.5707963},
                     {-ax * off_x, yaw + 1.5707963}};
        std::vector<Eigen::Isometry3d> placed;
        for (const auto& s : seats) {
            Eigen::Isometry3d pose;
            if (rng_.uniform() < 0.6 && place_free(c, at + s.offset, s.yaw, palette(), &pose))
                placed.push_back(pose);
        }
        if (placed.size() < 2) return;
        const int group = next_group_++;
        for (const Eigen::Isometry3d& pose : placed) add_instance(group, pose, c);
    }

    void poster() {
        const Wall& w = walls_[rng_.index(walls_.size())];
        const double width = rng_.uniform(0.3, 1.2), height = rng_.uniform(0.3, 1.0);
        if (w.length < width + 0.2) return;
        const double t = rng_.uniform(0.1, w.length - width - 0.1);
        const double z = rng_.uniform(0.9, std::max(0.95, scene_.ceiling - height - 0.3));
        FurnitureTemplate f;
        const double depth = rng_.uniform(0.004, 0.03);
        // Not behind furniture: a poster inside one copy of a row would make it differ from the
        // others in geometry, not just in paint.
        const Rect r = footprint(wall_pose(w, t), {width, depth, 0});
        for (const Rect& o : occupied_) {
            if (r.overlaps(o, 0.01)) return;
        }
        f.parts.push_back({{0, 0, z}, {width, depth, z + height}, Slot::kContent});
        place_furniture(f, wall_pose(w, t), palette(), scene_.mesh);
    }

    const SceneOptions& opt_;
    Scene& scene_;
    Rng& rng_;
    const PhotoLibrary* photos_;
    Rng photo_rng_;
    std::vector<Wall> walls_;
    std::vector<bool> row_wall_;  // walls holding a repeated row
    std::vector<Rect> occupied_;
    Rect main_;
    int next_group_ = 0;
};

}  // namespace

void SceneOptions::validate() const {
    auto fail = [](const std::string& what) { throw InvalidArgument("SceneOptions." + what); };
    if (!(clutter > 0.0 && clutter <= 4.0))
        fail("clutter = " + std::to_string(clutter) + ": must be in (0, 4]");
    if (repeated_groups < 1 || repeated_groups > 8)
        fail("repeated_groups = " + std::to_string(repeated_groups) + ": must be in [1, 8]");
    if (repeated_groups_min < 0 || repeated_groups_min > repeated_groups)
        fail("repeated_groups_min = " + std::to_string(repeated_groups_min) +
             ": must be in [0, repeated_groups]");
    if (repeated_min < 2 || repeated_max < repeated_min || repeated_max > 8)
        fail("repeated_min/max = " + std::to_string(repeated_min) + "/" +
             std::to_string(repeated_max) + ": need 2 <= min <= max <= 8");
    if (!(free_radius >= 0.0 && free_radius <= 2.0))
        fail("free_radius = " + std::to_string(free_radius) + ": must be in [0, 2] m");
}

bool RepeatedInstance::contains(const Eigen::Vector3d& p_world, double margin) const {
    const Eigen::Vector3d local = pose.inverse() * p_world;
    return (local.cwiseAbs() - half).maxCoeff() <= margin;
}

Scene generate_scene(const SceneOptions& options, Rng& rng, const PhotoLibrary* photos) {
    options.validate();
    Scene scene;
    Builder(options, scene, rng, photos).build();
    return scene;
}

}  // namespace gmf::data::synth
