#pragma once
// Internal: fast, locale-independent number output for the text writers.
// Doubles are written in the shortest form that reads back to the same value.
#include <charconv>
#include <cmath>
#include <cstdint>
#include <string>

namespace headforge::io::detail {

inline void append_double(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

inline void append_int(std::string& out, std::int64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

/// A colour channel in [0, 1] as a byte value 0..255 (rounded; values out of
/// range and NaN are clamped, NaN to 0).
inline int color_channel_to_byte(double c) {
  if (!(c > 0.0)) return 0;
  if (c >= 1.0) return 255;
  return static_cast<int>(std::lround(c * 255.0));
}

/// Appends the three values of row i of M, each after a space: " x y z".
template <class Matrix>
inline void append_row3(std::string& out, const Matrix& M, int i) {
  for (int k = 0; k < 3; ++k) {
    out += ' ';
    append_double(out, M(i, k));
  }
}

/// One point of a text vertex list (OFF, XYZ): "x y z", then " nx ny nz"
/// when `N` is given and the colour as bytes " r g b" when `C` is given.
template <class Matrix>
inline void append_point_row(std::string& out, const Matrix& P, const Matrix* N, const Matrix* C, int i) {
  append_double(out, P(i, 0));
  for (int k = 1; k < 3; ++k) {
    out += ' ';
    append_double(out, P(i, k));
  }
  if (N) append_row3(out, *N, i);
  if (C)
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      append_int(out, color_channel_to_byte((*C)(i, k)));
    }
}

}  // namespace headforge::io::detail
