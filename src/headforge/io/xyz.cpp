#include "headforge/io/xyz.h"

#include <cmath>
#include <vector>

#include "headforge/core/errors.h"
#include "headforge/io/number_format.h"
#include "headforge/io/text_cursor.h"

namespace headforge::io {

namespace {

using detail::TextCursor;

bool integer_colors(const std::string_view* t, const double* v) {
  for (int k = 0; k < 3; ++k)
    if (!detail::looks_integer(t[k]) || v[k] < 0 || v[k] > 255) return false;
  int zeros = 0, ones = 0;
  for (int k = 0; k < 3; ++k) {
    zeros += v[k] == 0;
    ones += std::abs(v[k]) == 1;
  }
  return !(zeros == 2 && ones == 1);  // "0 0 1" is a normal
}

}  // namespace

PointCloud parse_xyz(std::string_view data, const std::string& name, const ReadOptions& opt) {
  TextCursor cur(data, name, '#', /*comma_is_blank=*/true);
  std::vector<double> pos, nrm, col, inten;
  int columns = 0;
  bool has_n = false, has_c = false, has_i = false, color_is_int = true;
  int color_col = -1, normal_col = -1;
  std::int64_t block_expected = -1, block_count = 0;
  int block_line = 0;
  std::string_view tok[16];
  double val[16];
  auto close_block = [&] {
    if (block_expected >= 0 && block_count != block_expected)
      cur.fail_at(block_line, "the point count says " + std::to_string(block_expected) + " points, but " +
                                  std::to_string(block_count) + " follow");
  };
  while (true) {
    // "//" comment lines
    if (!cur.next_content_line()) break;
    if (data.data() + data.size() - cur.position() >= 2 && cur.position()[0] == '/' && cur.position()[1] == '/') {
      cur.next_line();
      continue;
    }
    int n = 0;
    for (std::string_view t = cur.token(); !t.empty(); t = cur.token()) {
      if (n == 16) cur.fail("too many values on a line (at most 9 columns are supported)");
      tok[n++] = t;
    }
    if (n == 1) {
      const std::int64_t c = cur.integer(tok[0], "point count");
      if (c < 0) cur.fail("negative point count");
      close_block();
      if (static_cast<long double>(c) * 6 > static_cast<long double>(detail::bytes_left(cur.position(), data)) + 1)
        cur.fail("truncated file or wrong count: the point count " + std::to_string(c) +
                 " is larger than the rest of the file can hold");
      block_expected = c;
      block_count = 0;
      block_line = cur.line();
      pos.reserve(pos.size() + 3 * static_cast<size_t>(c));
      cur.next_line();
      continue;
    }
    for (int k = 0; k < n; ++k) val[k] = cur.number(tok[k], "point value");
    if (columns == 0) {
      columns = n;
      switch (n) {
        case 3: break;
        case 4: has_i = true; break;
        case 6:
          if (integer_colors(tok + 3, val + 3)) {
            has_c = true;
            color_col = 3;
          } else {
            has_n = true;
            normal_col = 3;
          }
          break;
        case 7:
          has_i = true;
          has_c = true;
          color_col = 4;
          break;
        case 9:
          has_n = true;
          normal_col = 3;
          has_c = true;
          color_col = 6;
          break;
        default:
          cur.fail(std::to_string(n) + " values on a line; expected 3 (x y z), 4, 6, 7 or 9 columns");
      }
      if (has_c)
        for (int k = 0; k < 3; ++k) color_is_int = color_is_int && detail::looks_integer(tok[color_col + k]);
    } else if (n != columns) {
      cur.fail(std::to_string(n) + " values on this line, but the file's first point has " + std::to_string(columns));
    }
    if (!std::isfinite(val[0]) || !std::isfinite(val[1]) || !std::isfinite(val[2]))
      cur.fail("point " + std::to_string(pos.size() / 3) + " has a non-finite coordinate");
    pos.insert(pos.end(), val, val + 3);
    if (has_n) nrm.insert(nrm.end(), val + normal_col, val + normal_col + 3);
    if (has_c)
      for (int k = 0; k < 3; ++k) col.push_back(color_is_int ? val[color_col + k] / 255.0 : val[color_col + k]);
    if (has_i) inten.push_back(val[3]);
    ++block_count;
    cur.next_line();
  }
  close_block();
  if (pos.empty()) throw InvalidInput(name + ": the file holds no points");
  PointCloud c;
  const auto np = static_cast<Eigen::Index>(pos.size() / 3);
  c.P = Eigen::Map<const RowMatX3d>(pos.data(), np, 3);
  if (has_n) c.N = Eigen::Map<const RowMatX3d>(nrm.data(), np, 3);
  if (has_c) c.C = Eigen::Map<const RowMatX3d>(col.data(), np, 3);
  if (has_i && opt.keep_scalars) c.scalars["intensity"] = Eigen::Map<const Eigen::VectorXd>(inten.data(), np);
  return c;
}

std::string format_xyz(const PointCloud& c, const WriteOptions& opt) {
  const bool n = opt.write_normals && c.has_normals();
  const bool col = opt.write_colors && c.has_colors();
  std::string out;
  out.reserve(static_cast<size_t>(c.size()) * (60 + (n ? 60 : 0) + (col ? 12 : 0)));
  for (int i = 0; i < c.size(); ++i) {
    if (!c.P.row(i).allFinite())
      throw InvalidInput("point cloud to write: point " + std::to_string(i) + " has a non-finite coordinate");
    detail::append_point_row(out, c.P, n ? &c.N : nullptr, col ? &c.C : nullptr, i);
    out += '\n';
  }
  return out;
}

}  // namespace headforge::io
