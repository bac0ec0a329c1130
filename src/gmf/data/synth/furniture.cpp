// SPDX-License-Identifier: MIT
#include "gmf/data/synth/furniture.hpp"

#include <algorithm>

namespace gmf::data::synth {

namespace {

using V3 = Eigen::Vector3d;

void add(std::vector<Part>& parts, V3 lo, V3 hi, Slot slot) { parts.push_back({lo, hi, slot}); }

// Books, boxes and binders on a board: their gaps and heights are what makes one shelf's FPFH
// signature differ from a blank box.
void fill_board(std::vector<Part>& parts, double x0, double x1, double z, double gap, double depth,
                Rng& rng) {
    double x = x0 + rng.uniform(0.0, 0.1);
    while (x < x1 - 0.03) {
        if (rng.uniform() < 0.25) {
            x += rng.uniform(0.05, 0.25);
            continue;
        }
        const double w = std::min(rng.uniform(0.02, 0.07), x1 - x);
        const double h = std::min(gap - 0.02, rng.uniform(0.12, 0.32));
        const double d = std::min(depth - 0.02, rng.uniform(0.12, 0.28));
        if (h > 0.05) add(parts, {x, 0.01, z}, {x + w, 0.01 + d, z + h}, Slot::kContent);
        x += w + rng.uniform(0.0, 0.01);
    }
}

FurnitureTemplate cabinet(double ceiling, Rng& rng) {
    FurnitureTemplate t;
    const double W = rng.uniform(0.45, 1.0), D = rng.uniform(0.35, 0.6);
    const double H = std::min(ceiling - 0.3, rng.uniform(0.7, 2.0));
    t.size = {W, D + 0.05, H + 0.03};
    auto& p = t.parts;
    const double plinth = rng.uniform(0.05, 0.12);
    add(p, {0.03, 0.0, 0.0}, {W - 0.03, D - 0.04, plinth}, Slot::kBase);
    add(p, {0.0, 0.0, plinth}, {W, D, H}, Slot::kBody);
    add(p, {-0.01, 0.0, H}, {W + 0.01, D + 0.01, H + 0.03}, Slot::kBody);
    // Doors or drawers on the front, each with a handle: one or two columns, optional drawer row.
    const int columns = W > 0.7 ? 2 : 1;
    const bool drawer = rng.uniform() < 0.5;
    const double top = H - 0.02, split = drawer ? top - rng.uniform(0.15, 0.25) : top;
    const bool knob = rng.uniform() < 0.5;
    for (int c = 0; c < columns; ++c) {
        const double x0 = W * c / columns + 0.005, x1 = W * (c + 1) / columns - 0.005;
        add(p, {x0, D, plinth + 0.01}, {x1, D + 0.02, split - 0.005}, Slot::kFront);
        const double hx = (columns == 2 && c == 0) ? x1 - 0.06 : x0 + 0.04;
        const double hz = std::min(split - 0.15, plinth + (split - plinth) * 0.6);
        if (knob) {
            add(p, {hx, D + 0.02, hz}, {hx + 0.03, D + 0.05, hz + 0.03}, Slot::kDetail);
        } else {
            add(p, {hx, D + 0.02, hz}, {hx + 0.025, D + 0.045, hz + 0.14}, Slot::kDetail);
        }
        if (drawer) {
            add(p, {x0, D, split + 0.005}, {x1, D + 0.02, top}, Slot::kFront);
            const double mx = 0.5 * (x0 + x1);
            add(p, {mx - 0.06, D + 0.02, split + 0.06}, {mx + 0.06, D + 0.045, split + 0.085},
                Slot::kDetail);
        }
    }
    return t;
}

FurnitureTemplate shelf(double ceiling, Rng& rng) {
    FurnitureTemplate t;
    const double W = rng.uniform(0.6, 1.2), D = rng.uniform(0.25, 0.4);
    const double H = std::min(ceiling - 0.2, rng.uniform(0.9, 2.1));
    const double th = rng.uniform(0.018, 0.035);
    t.size = {W, D, H};
    auto& p = t.parts;
    add(p, {0, 0, 0}, {th, D, H}, Slot::kBody);
    add(p, {W - th, 0, 0}, {W, D, H}, Slot::kBody);
    add(p, {th, 0, H - th}, {W - th, D, H}, Slot::kBody);
    add(p, {th, 0, 0}, {W - th, D, 0.08}, Slot::kBase);
    add(p, {th, 0, 0.08}, {W - th, 0.01, H - th}, Slot::kFront);
    const int boards = std::max(1, int((H - 0.1) / rng.uniform(0.3, 0.42)));
    const double gap = (H - 0.08 - th) / (boards + 1);
    for (int b = 0; b <= boards; ++b) {
        const double z = 0.08 + b * gap;
        if (b > 0) add(p, {th, 0, z}, {W - th, D, z + th}, Slot::kBody);
        if (rng.uniform() < 0.8) fill_board(p, th, W - th, z + (b > 0 ? th : 0), gap - th, D, rng);
    }
    return t;
}

FurnitureTemplate table(bool desk, Rng& rng) {
    FurnitureTemplate t;
    const double W = desk ? rng.uniform(1.0, 1.6) : rng.uniform(0.8, 1.8);
    const double D = desk ? rng.uniform(0.55, 0.8) : rng.uniform(0.6, 1.0);
    const double H = rng.uniform(0.70, 0.78), top = rng.uniform(0.025, 0.05);
    t.size = {W, D, H};
    auto& p = t.parts;
    add(p, {0, 0, H - top}, {W, D, H}, Slot::kBody);
    const double leg = rng.uniform(0.035, 0.07), in = rng.uniform(0.02, 0.08);
    if (desk) {
        // A drawer block on one side and a panel leg on the other.
        const double bw = rng.uniform(0.35, 0.45);
        add(p, {in, in, 0}, {in + 0.03, D - in, H - top}, Slot::kBase);
        add(p, {W - in - bw, in, 0}, {W - in, D - in, H - top}, Slot::kFront);
        for (int k = 0; k < 3; ++k) {
            const double z = (H - top) * (k + 0.55) / 3.0;
            const double x = W - in - 0.5 * bw;
            add(p, {x - 0.05, D - in, z}, {x + 0.05, D - in + 0.025, z + 0.02}, Slot::kDetail);
        }
    } else {
        for (double x : {in, W - in - leg}) {
            for (double y : {in, D - in - leg}) {
                add(p, {x, y, 0}, {x + leg, y + leg, H - top}, Slot::kBase);
            }
        }
    }
    // Clutter on the top: monitors, boxes, books.
    const int items = int(rng.uniform(0, desk ? 4 : 3));
    for (int k = 0; k < items; ++k) {
        const double w = rng.uniform(0.08, 0.45), d = rng.uniform(0.05, 0.35);
        const double h = rng.uniform(0.03, 0.4);
        const double x = rng.uniform(0, std::max(0.01, W - w)), y = rng.uniform(0, D - d);
        add(p, {x, y, H}, {x + w, y + d, H + h}, Slot::kContent);
    }
    return t;
}

FurnitureTemplate chair(Rng& rng) {
    FurnitureTemplate t;
    const double W = rng.uniform(0.4, 0.5), D = rng.uniform(0.4, 0.5);
    const double seat = rng.uniform(0.42, 0.48), back = rng.uniform(0.35, 0.5);
    const double leg = rng.uniform(0.025, 0.045);
    t.size = {W, D, seat + back};
    auto& p = t.parts;
    add(p, {0, 0, seat - 0.04}, {W, D, seat}, Slot::kBody);
    for (double x : {0.0, W - leg}) {
        for (double y : {0.0, D - leg})
            add(p, {x, y, 0}, {x + leg, y + leg, seat - 0.04}, Slot::kBase);
    }
    add(p, {0, 0, seat}, {W, 0.035, seat + back}, Slot::kFront);
    return t;
}

FurnitureTemplate sofa(Rng& rng) {
    FurnitureTemplate t;
    const double W = rng.uniform(1.4, 2.2), D = rng.uniform(0.75, 0.95);
    const double seat = rng.uniform(0.38, 0.45), back = rng.uniform(0.75, 0.9);
    const double arm = rng.uniform(0.12, 0.25), armh = seat + rng.uniform(0.15, 0.25);
    t.size = {W, D, back};
    auto& p = t.parts;
    add(p, {arm, 0.0, 0.1}, {W - arm, D, seat}, Slot::kBody);
    add(p, {arm, 0.0, 0.0}, {W - arm, D - 0.05, 0.1}, Slot::kBase);
    add(p, {arm, 0.0, seat}, {W - arm, rng.uniform(0.18, 0.25), back}, Slot::kBody);
    add(p, {0, 0, 0}, {arm, D, armh}, Slot::kFront);
    add(p, {W - arm, 0, 0}, {W, D, armh}, Slot::kFront);
    const int cushions = 1 + int(rng.uniform(0, 3));
    for (int k = 0; k < cushions; ++k) {
        const double x = arm + (W - 2 * arm) * (k + 0.5) / cushions;
        add(p, {x - 0.2, 0.22, seat}, {x + 0.2, 0.36, seat + 0.35}, Slot::kContent);
    }
    return t;
}

FurnitureTemplate boxes(Rng& rng) {
    FurnitureTemplate t;
    auto& p = t.parts;
    double z = 0.0, W = 0.0, D = 0.0;
    const int n = 1 + int(rng.uniform(0, 3));
    double w = rng.uniform(0.3, 0.8), d = rng.uniform(0.25, 0.6);
    for (int k = 0; k < n; ++k) {
        const double h = rng.uniform(0.15, 0.5);
        const double ox = rng.uniform(0, 0.05), oy = rng.uniform(0, 0.05);
        add(p, {ox, oy, z}, {ox + w, oy + d, z + h}, k == 0 ? Slot::kBody : Slot::kContent);
        W = std::max(W, ox + w);
        D = std::max(D, oy + d);
        z += h;
        w *= rng.uniform(0.6, 1.0);
        d *= rng.uniform(0.6, 1.0);
    }
    t.size = {W, D, z};
    return t;
}

FurnitureTemplate pillar(double ceiling, Rng& rng) {
    FurnitureTemplate t;
    const double w = rng.uniform(0.25, 0.6), d = rng.uniform(0.25, 0.6);
    t.size = {w, d, ceiling};
    add(t.parts, {0, 0, 0}, {w, d, ceiling}, Slot::kBody);
    add(t.parts, {-0.01, -0.01, 0}, {w + 0.01, d + 0.01, 0.1}, Slot::kBase);
    return t;
}

}  // namespace

FurnitureTemplate make_furniture(FurnitureKind kind, double ceiling, Rng& rng) {
    FurnitureTemplate t;
    switch (kind) {
        case FurnitureKind::kCabinet:
            t = cabinet(ceiling, rng);
            break;
        case FurnitureKind::kShelf:
            t = shelf(ceiling, rng);
            break;
        case FurnitureKind::kTable:
            t = table(false, rng);
            break;
        case FurnitureKind::kDesk:
            t = table(true, rng);
            break;
        case FurnitureKind::kChair:
            t = chair(rng);
            break;
        case FurnitureKind::kSofa:
            t = sofa(rng);
            break;
        case FurnitureKind::kBoxes:
            t = boxes(rng);
            break;
        case FurnitureKind::kPillar:
            t = pillar(ceiling, rng);
            break;
    }
    t.kind = kind;
    return t;
}

Eigen::AlignedBox3d part_bounds(const FurnitureTemplate& t) {
    Eigen::AlignedBox3d box;
    for (const Part& part : t.parts) {
        box.extend(part.lo);
        box.extend(part.hi);
    }
    return box;
}

void place_furniture(const FurnitureTemplate& t, const Eigen::Isometry3d& pose,
                     const std::vector<int>& palette, Mesh& mesh) {
    for (const Part& part : t.parts) {
        Eigen::Isometry3d box = pose;
        box.translate(0.5 * (part.lo + part.hi));
        mesh.add_box(box, 0.5 * (part.hi - part.lo), palette.at(static_cast<int>(part.slot)));
    }
}

}  // namespace gmf::data::synth
