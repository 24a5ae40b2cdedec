// The projection parameters as a caller names them: the CLI's options (--min-support) and the Python
// module's keywords (min_support) are the same nine, with one help text each and one conversion to
// Params, checked in one place.
#pragma once

#include <lsproj/params.hpp>

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace lsproj {

// How a parameter is spelled in messages: "--min-support" (the CLI) or "min_support" (Python).
enum class Spelling { cli, python };

struct ParamDoc {
  std::string_view name;   // "min-support"
  std::string_view value;  // "M": what the value looks like
  std::string_view help;
  std::string spelled(Spelling s) const;
};
// In the order the CLI's help lists them.
std::span<const ParamDoc> param_docs();
const ParamDoc& param_doc(std::string_view name);

// The number a whole string spells ("1e-3", "inf"), or nullopt.
std::optional<double> parse_number(const std::string& text);

// The parameters as given; unset: the library's automatic default.
struct ParamOptions {
  std::optional<std::string> fit, normal_weights, scale, preset;
  std::optional<int> fit_scales, max_iters;
  std::optional<double> scale_factor, eps;
  std::optional<std::size_t> min_support;
  // The names given (a planned part takes none: the plan fixed them).
  std::vector<std::string> given(Spelling s = Spelling::cli) const;
  // The parameters; UsageError naming the parameter where a value is wrong.
  Params params(Spelling s = Spelling::cli) const;
};

}  // namespace lsproj
