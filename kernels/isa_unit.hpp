// What every per-instruction-set translation unit (kernels/*_isa.cpp) shares: the name of the set
// it is compiled for, and the one fixed order in which the kernels combine their 8 logical lanes.
#pragma once

#include <cstddef>

#ifndef LSPROJ_ISA_NAME
#error "LSPROJ_ISA_NAME must name the instruction set this file is compiled for"
#endif
#define LSPROJ_CONCAT2(a, b) a##b
#define LSPROJ_CONCAT(a, b) LSPROJ_CONCAT2(a, b)
#define LSPROJ_STRING2(a) #a
#define LSPROJ_STRING(a) LSPROJ_STRING2(a)

namespace lsproj::kernels {
namespace {  // internal linkage: each unit is compiled with its own instruction set's flags

// Sums go into 8 logical lanes (element i into lane i % 8) whatever the register width.
constexpr std::size_t kLanes = 8;

// The lanes combined in the one fixed order every instruction set uses.
[[maybe_unused]] double lane_sum(const double* v) {
  return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
}

}  // namespace
}  // namespace lsproj::kernels
