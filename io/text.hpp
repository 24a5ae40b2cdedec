// Number parsing and shortest round-trip formatting for the text formats (XYZ and ascii PLY):
// a value written and read back is the same value.
#pragma once

#include <lsproj/cloud.hpp>

#include <string>
#include <string_view>
#include <vector>

namespace lsproj::io {

// Parses a whole token as a double (accepts "nan", "inf"); false if it is not a number.
bool parse_double(std::string_view token, double& out);
// Parses a whole token into the native bytes of type t at dst; false if invalid or out of range.
bool parse_scalar(std::string_view token, ScalarType t, std::uint8_t* dst);

// Appends the shortest text that reads back as v.
void append_double(std::string& out, double v);
// Appends the native value of type t stored at p.
void append_raw(std::string& out, ScalarType t, const std::uint8_t* p);
// Appends the value of column `col` at row i in its own type.
void append_value(std::string& out, const AttributeColumn& col, std::size_t i);

// Splits on runs of whitespace (delimiter ' ') or on single commas (delimiter ','), trimming
// whitespace around comma-separated fields.
void split_fields(std::string_view line, char delimiter, std::vector<std::string_view>& fields);

}  // namespace lsproj::io
