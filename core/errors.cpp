#include <lsproj/errors.hpp>

namespace lsproj {

namespace {
std::string join(const std::string& file, const std::string& position, const std::string& problem) {
  std::string s = file;
  if (!position.empty()) s += ": " + position;
  return s + ": " + problem;
}
}  // namespace

InputError::InputError(const std::string& file, const std::string& position, const std::string& problem)
    : Error(join(file, position, problem)) {}

Cancelled::Cancelled() : Error("cancelled") {}

OutputError::OutputError(const std::string& file, const std::string& problem)
    : Error(join(file, "", problem)) {}

}  // namespace lsproj
