// SPDX-License-Identifier: MIT
#pragma once

#include "gmf/evaluation/metrics.hpp"
#include "gmf/evaluation/protocol.hpp"
#include "gmf/evaluation/report.hpp"
