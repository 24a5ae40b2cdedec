#include "support.hpp"

#include "cli/app.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

namespace lsproj::test {

namespace fs = std::filesystem;

std::string temp_dir(const std::string& name) {
  const fs::path dir = fs::path(LSPROJ_TEST_TMP) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

nlohmann::json read_json(const std::string& path) {
  return nlohmann::json::parse(read_bytes(path));
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

bool exists(const std::string& path) {
  return fs::exists(path);
}

std::vector<std::string> list_dir(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

Cloud make_cloud(const std::vector<Vec3>& points) {
  Cloud c;
  for (const auto& p : points) c.push_point(p.x(), p.y(), p.z());
  return c;
}

Cloud grid_plane(int n) {
  Cloud c;
  const double half = (n - 1) / 2.0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) c.push_point(i - half, j - half, 0.0);
  return c;
}

LiteralResult literal_point_lsp(const std::vector<Vec3>& cloud, const Vec3& p, const EngineParams& prm) {
  std::vector<Vec3> S = cloud;
  double t = 0.0;
  LiteralResult r{p, 0, 0, StopReason::converged, {}};
  std::uint32_t K = 0;
  while (K < static_cast<std::uint32_t>(prm.max_iters)) {
    K = K + 1;
    std::vector<double> alpha;
    double c0 = 0.0;
    Vec3 c = Vec3::Zero();
    for (const auto& q : S) {
      const double d = (p - q).norm() / prm.h;
      alpha.push_back(1.0 / (1.0 + d * d * d * d));
      c0 += alpha.back();
      c += alpha.back() * q;
    }
    const Vec3 m = c / c0 - p;
    const double t_star = m.norm();
    r.point = c / c0;
    r.K = K;
    r.support = S.size();
    r.set_sizes.push_back(S.size());
    if (std::abs(t - t_star) < prm.eps) {
      r.stop = StopReason::converged;
      return r;
    }
    const double a_max = *std::max_element(alpha.begin(), alpha.end());
    const double a_mean = c0 / S.size();
    const double a_lim = K < 11 ? a_mean + (a_max - a_mean) / (12 - K) : a_mean + (a_max - a_mean) / 2;
    std::vector<Vec3> next;
    for (std::size_t i = 0; i < S.size(); ++i)
      if (alpha[i] >= std::min(a_lim, a_max)) next.push_back(S[i]);
    if (next.size() < prm.min_support) {
      if (K > 1 || S.size() < prm.min_support) {
        r.stop = StopReason::min_support;
        return r;
      }
      // Pass 1: the m heaviest points, every point as heavy as the m-th kept.
      std::vector<double> sorted = alpha;
      std::sort(sorted.begin(), sorted.end(), std::greater<>());
      const double mth = sorted[prm.min_support - 1];
      next.clear();
      for (std::size_t i = 0; i < S.size(); ++i)
        if (alpha[i] >= mth) next.push_back(S[i]);
    }
    S = next;
    t = t_star;
  }
  r.stop = StopReason::max_iters;
  return r;
}

std::string lsproj_binary() {
  return std::string(LSPROJ_TEST_TMP) + "/../../lsproj";
}

int run_cli(const std::vector<std::string>& args) {
  return cli::run(args);
}

void add_direct_sums(const CloudView& pts, std::uint32_t begin, std::uint32_t end, const double q[3],
                     const kernels::WeightScale& scale, double& c0, double c[3]) {
  for (std::uint32_t i = begin; i < end; ++i) {
    const double d[3] = {pts.x[i] - q[0], pts.y[i] - q[1], pts.z[i] - q[2]};
    const double u = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) * scale.inv_r2;
    const double w = 1.0 / (scale.bias + u * u);
    c0 += w;
    for (int a = 0; a < 3; ++a) c[a] += w * d[a];
  }
}

double outside_box(const double c[3], const double mid[3], const double half[3]) {
  double d2 = 0.0;
  for (int a = 0; a < 3; ++a) {
    const double d = std::max(0.0, std::abs(c[a] - mid[a]) - half[a]);
    d2 += d * d;
  }
  return std::sqrt(d2);
}

std::string pdal_dir() {
  if (const char* dir = std::getenv("LSPROJ_PDAL_DIR"))
    return dir;  // elsewhere, or (a test of the gates) none
  return std::string(LSPROJ_SOURCE_DIR) + "/../shared/data/pdal-las";
}

std::string e57_dir() {
  if (const char* dir = std::getenv("LSPROJ_E57_DIR")) return dir;
  return std::string(LSPROJ_SOURCE_DIR) + "/../shared/data/e57";
}

namespace {

std::uint32_t crc32c(const std::string& data) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (const unsigned char b : data) {
    crc ^= b;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ ((crc & 1) ? 0x82F63B78u : 0u);
  }
  return crc ^ 0xFFFFFFFFu;
}

std::uint64_t u64_at(const std::string& bytes, std::size_t at) {
  std::uint64_t v;
  std::memcpy(&v, bytes.data() + at, 8);
  return v;
}

}  // namespace

std::string with_crcs(std::string bytes) {
  for (std::size_t page = 0; page + 1024 <= bytes.size(); page += 1024) {
    const std::uint32_t c = crc32c(bytes.substr(page, 1020));
    for (int k = 0; k < 4; ++k)
      bytes[page + 1020 + static_cast<std::size_t>(k)] = static_cast<char>(c >> (24 - 8 * k));
  }
  return bytes;
}

std::string logical_bytes(const std::string& file) {
  std::string out;
  for (std::size_t page = 0; page + 1024 <= file.size(); page += 1024) out += file.substr(page, 1020);
  return out;
}

std::string e57_with_xml(const std::string& head, const std::string& xml) {
  std::string logical = head + xml;
  logical.resize((logical.size() + 1019) / 1020 * 1020, '\0');
  std::string file;
  for (std::size_t k = 0; k < logical.size(); k += 1020)
    file += logical.substr(k, 1020) + std::string(4, '\0');
  const auto put64 = [&](std::size_t at, std::uint64_t v) {  // little-endian, byte by byte
    for (std::size_t b = 0; b < 8; ++b) file[at + b] = static_cast<char>((v >> (8 * b)) & 0xFF);
  };
  const std::uint64_t xml_physical = head.size() / 1020 * 1024 + head.size() % 1020;
  put64(16, file.size());
  put64(24, xml_physical);
  put64(32, xml.size());
  return with_crcs(file);
}

std::pair<std::string, std::string> e57_head_and_xml(const std::string& file) {
  const std::string logical = logical_bytes(file);
  const std::uint64_t xml_physical = u64_at(file, 24);
  const std::size_t head = xml_physical / 1024 * 1020 + xml_physical % 1024;
  return {logical.substr(0, head), logical.substr(head, u64_at(file, 32))};
}

std::string decoder_modules() {
  return std::string(LSPROJ_TEST_TMP) + "/../../decoders/node_modules";
}

}  // namespace lsproj::test
