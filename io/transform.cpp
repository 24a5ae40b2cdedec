#include "io/transform.hpp"

#include <lsproj/errors.hpp>
#include "io/atomic_file.hpp"
#include "io/byte_reader.hpp"
#include "io/text.hpp"

#include <Eigen/LU>

#include <cmath>
#include <sstream>

namespace lsproj::io {

namespace {
constexpr std::size_t kMaxLine = 4096;
constexpr std::uint64_t kMaxBytes = 1 << 16;  // 4 rows, with room for comments
}  // namespace

Eigen::Matrix4d read_transform(const std::string& path) {
  ByteReader in(path);
  Eigen::Matrix4d t;
  int row = 0, line_no = 0;
  std::string line;
  while (in.read_line(line, kMaxLine)) {
    ++line_no;
    if (in.offset() > kMaxBytes)
      throw InputError(path, "line " + std::to_string(line_no),
                       "transform file longer than the limit of " + std::to_string(kMaxBytes) + " bytes");
    if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    std::istringstream words(line);
    std::string word;
    int col = 0;
    while (words >> word) {
      const std::string at = "line " + std::to_string(line_no);
      if (row >= 4) throw InputError(path, at, "more than 4 rows");
      if (col >= 4) throw InputError(path, at, "more than 4 numbers in a row");
      double v;
      if (!parse_double(word, v) || !std::isfinite(v))
        throw InputError(path, at, "'" + word + "' is not a finite number");
      t(row, col++) = v;
    }
    if (col == 0) continue;
    if (col != 4)
      throw InputError(path, "line " + std::to_string(line_no),
                       "a row needs 4 numbers, found " + std::to_string(col));
    ++row;
  }
  if (row != 4)
    throw InputError(path, "line " + std::to_string(line_no),
                     "a transform needs 4 rows, found " + std::to_string(row));
  if (t.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
    throw InputError(path, "row 4", "the last row must be 0 0 0 1");
  const Eigen::Matrix3d r = t.topLeftCorner<3, 3>();
  if ((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 || r.determinant() < 0)
    throw InputError(path, "rows 1-3",
                     "the upper-left 3 x 3 block is not a rotation (orthonormal, determinant +1)");
  return t;
}

std::string format_transform(const Eigen::Matrix4d& t) {
  std::string s;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      if (c) s += ' ';
      append_double(s, t(r, c));
    }
    s += '\n';
  }
  return s;
}

void write_transform(const std::string& path, const Eigen::Matrix4d& t) {
  AtomicFile f(path);
  f.write(format_transform(t));
  f.commit();
}

}  // namespace lsproj::io
