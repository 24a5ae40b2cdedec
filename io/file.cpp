// The public one-call reading and writing of point files (<lsproj/io.hpp>) over the chunk stages.
#include <lsproj/io.hpp>

#include "io/atomic_file.hpp"
#include "io/format.hpp"

namespace lsproj {

struct FileLayout {
  io::Layout layout;
};

PointFile read(const std::string& path, std::optional<std::size_t> scan) {
  auto loaded = io::read_cloud(path, 1 << 16, {scan});
  return {std::move(loaded.cloud), std::make_shared<const FileLayout>(FileLayout{std::move(loaded.layout)})};
}

void write(const std::string& path, const Cloud& cloud) {
  io::write_cloud(path, cloud, io::Layout{});
}

void write(const std::string& path, const PointFile& file) {
  io::write_cloud(path, file.cloud, file.layout ? file.layout->layout : io::Layout{});
}

void remove_partial_outputs() noexcept {
  io::remove_open_temporaries();
}

}  // namespace lsproj
