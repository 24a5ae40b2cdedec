// Rigid transforms as text files: 4 lines of 4 numbers (a row-major 4 x 4 matrix mapping source
// coordinates to target coordinates), the form of `lsproj register`'s output and its --init input.
#pragma once

#include <Eigen/Core>

#include <string>

namespace lsproj::io {

// Reads and checks a transform file: 16 finite numbers (blank lines and '#' comments allowed), last
// row 0 0 0 1, rotation orthonormal with determinant +1 within 1e-6. Throws InputError naming the line.
Eigen::Matrix4d read_transform(const std::string& path);

// The file's text: each entry in shortest round-trip form.
std::string format_transform(const Eigen::Matrix4d& t);

// Writes the transform atomically (temporary file and rename).
void write_transform(const std::string& path, const Eigen::Matrix4d& t);

}  // namespace lsproj::io
