// SPDX-License-Identifier: MIT
// The process's memory, for long loops that must not grow (gmf evaluate's per-pair record,
// scripts/soak) and for benchmarks.
#pragma once

namespace gmf {

// Resident set size now, in MiB, from /proc/self/statm; 0 where that cannot be read.
double resident_mib();

}  // namespace gmf
