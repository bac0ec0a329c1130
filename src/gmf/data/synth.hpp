// SPDX-License-Identifier: MIT
// The built-in synthetic RGB-D dataset (`gmf synth`, docs/synth.md).
#pragma once

#include "gmf/data/synth/fragment.hpp"
#include "gmf/data/synth/fusion.hpp"
#include "gmf/data/synth/generator.hpp"
#include "gmf/data/synth/mesh.hpp"
#include "gmf/data/synth/neighbour_grid.hpp"
#include "gmf/data/synth/overlap.hpp"
#include "gmf/data/synth/raster.hpp"
#include "gmf/data/synth/scene.hpp"
#include "gmf/data/synth/sensor.hpp"
#include "gmf/data/synth/texture.hpp"
#include "gmf/data/synth/trajectory.hpp"
