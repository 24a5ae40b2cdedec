#include "io/text.hpp"

#include <charconv>
#include <cstring>
#include <limits>

namespace lsproj::io {

namespace {

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

template <class T>
bool parse_whole(std::string_view s, T& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

template <class T>
bool parse_into(std::string_view s, std::uint8_t* dst) {
  T v{};
  if (!parse_whole(s, v)) return false;
  std::memcpy(dst, &v, sizeof v);
  return true;
}

template <class T>
void append_number(std::string& out, T v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace

bool parse_double(std::string_view token, double& out) {
  return parse_whole(token, out);
}

bool parse_scalar(std::string_view s, ScalarType t, std::uint8_t* dst) {
  switch (t) {
    case ScalarType::i8:
      return parse_into<std::int8_t>(s, dst);
    case ScalarType::u8:
      return parse_into<std::uint8_t>(s, dst);
    case ScalarType::i16:
      return parse_into<std::int16_t>(s, dst);
    case ScalarType::u16:
      return parse_into<std::uint16_t>(s, dst);
    case ScalarType::i32:
      return parse_into<std::int32_t>(s, dst);
    case ScalarType::u32:
      return parse_into<std::uint32_t>(s, dst);
    case ScalarType::i64:
      return parse_into<std::int64_t>(s, dst);
    case ScalarType::u64:
      return parse_into<std::uint64_t>(s, dst);
    case ScalarType::f32:
      return parse_into<float>(s, dst);
    case ScalarType::f64:
      return parse_into<double>(s, dst);
  }
  return false;
}

void append_double(std::string& out, double v) {
  append_number(out, v);
}

void append_raw(std::string& out, ScalarType t, const std::uint8_t* p) {
  auto emit = [&](auto v) {
    std::memcpy(&v, p, sizeof v);
    append_number(out, v);
  };
  switch (t) {
    case ScalarType::i8:
      append_number(out, static_cast<int>(static_cast<std::int8_t>(*p)));
      break;
    case ScalarType::u8:
      append_number(out, static_cast<unsigned>(*p));
      break;
    case ScalarType::i16:
      emit(std::int16_t{});
      break;
    case ScalarType::u16:
      emit(std::uint16_t{});
      break;
    case ScalarType::i32:
      emit(std::int32_t{});
      break;
    case ScalarType::u32:
      emit(std::uint32_t{});
      break;
    case ScalarType::i64:
      emit(std::int64_t{});
      break;
    case ScalarType::u64:
      emit(std::uint64_t{});
      break;
    case ScalarType::f32:
      emit(float{});
      break;
    case ScalarType::f64:
      emit(double{});
      break;
  }
}

void append_value(std::string& out, const AttributeColumn& c, std::size_t i) {
  append_raw(out, c.type(), c.raw(i));
}

void split_fields(std::string_view line, char delimiter, std::vector<std::string_view>& fields) {
  fields.clear();
  if (delimiter == ',') {
    std::size_t start = 0;
    for (;;) {
      const std::size_t comma = line.find(',', start);
      fields.push_back(
          trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    return;
  }
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > start) fields.push_back(line.substr(start, i - start));
  }
}

}  // namespace lsproj::io
