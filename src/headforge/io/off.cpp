#include "headforge/io/off.h"

#include <cmath>
#include <limits>
#include <vector>

#include "headforge/core/errors.h"
#include "headforge/io/number_format.h"
#include "headforge/io/text_cursor.h"

namespace headforge::io {

using detail::TextCursor;

TriMesh parse_off(std::string_view data, const std::string& name, const ReadOptions& /*options*/) {
  TextCursor cur(data, name, '#');
  if (!cur.next_content_line()) throw InvalidInput(name + ": the file is empty");
  bool has_st = false, has_c = false, has_n = false;
  {
    const auto kw = cur.token();
    std::string_view k = kw;
    if (k.size() < 3 || k.substr(k.size() - 3) != "OFF")
      cur.fail("not an OFF file (the first keyword is '" + std::string(kw.substr(0, 40)) + "', expected OFF, COFF, NOFF, ...)");
    k.remove_suffix(3);
    if (k.substr(0, 2) == "ST") {
      has_st = true;
      k.remove_prefix(2);
    }
    if (!k.empty() && k[0] == 'C') {
      has_c = true;
      k.remove_prefix(1);
    }
    if (!k.empty() && k[0] == 'N') {
      has_n = true;
      k.remove_prefix(1);
    }
    if (!k.empty()) cur.fail("unsupported OFF variant '" + std::string(kw.substr(0, 40)) + "'");
  }
  if (cur.at_eol()) {
    cur.next_line();
    if (!cur.next_content_line()) cur.fail("truncated file: missing vertex and face counts");
  }
  const int count_line = cur.line();
  const std::int64_t nv = cur.integer(cur.token(), "vertex count");
  const std::int64_t nf = cur.integer(cur.token(), "face count");
  if (!cur.at_eol()) cur.integer(cur.token(), "edge count");
  if (nv < 0 || nf < 0) cur.fail("negative vertex or face count");
  cur.next_line();
  // Each vertex line holds at least "x y z" (6 bytes) and each face line
  // "3 a b c" (8 bytes): reject header counts the data cannot hold.
  const long double need = 6.0L * nv + 8.0L * nf;
  if (need > static_cast<long double>(detail::bytes_left(cur.position(), data)) + 2 ||
      nv > std::numeric_limits<int>::max() || nf > std::numeric_limits<int>::max())
    cur.fail_at(count_line, "truncated file or wrong counts: the header declares " + std::to_string(nv) +
                                " vertices and " + std::to_string(nf) + " faces, more than the remaining " +
                                std::to_string(detail::bytes_left(cur.position(), data)) + " bytes can hold");

  TriMesh m;
  const int n = static_cast<int>(nv);
  m.V.resize(n, 3);
  if (has_n) m.N.resize(n, 3);
  if (has_c) m.C.resize(n, 3);
  RowMatX2d st;
  if (has_st) st.resize(n, 2);
  for (int i = 0; i < n; ++i) {
    if (!cur.next_content_line())
      cur.fail("truncated file: expected " + std::to_string(nv) + " vertices, found " + std::to_string(i));
    for (int k = 0; k < 3; ++k) m.V(i, k) = cur.number(cur.token(), "vertex coordinate");
    if (!m.V.row(i).allFinite()) cur.fail("vertex " + std::to_string(i) + " has a non-finite coordinate");
    if (has_n)
      for (int k = 0; k < 3; ++k) m.N(i, k) = cur.number(cur.token(), "vertex normal");
    if (has_c) {
      std::string_view t[3];
      for (int k = 0; k < 3; ++k) t[k] = cur.token();
      for (int k = 0; k < 3; ++k) {
        const double c = cur.number(t[k], "vertex colour");
        m.C(i, k) = detail::looks_integer(t[k]) ? c / 255.0 : c;
      }
      if (!has_st) {
        // optional alpha
        if (!cur.at_eol()) cur.number(cur.token(), "vertex alpha");
      } else {
        // with ST, alpha is present when five values remain
        std::vector<std::string_view> rest;
        while (!cur.at_eol()) rest.push_back(cur.token());
        if (rest.size() < 2) cur.fail("missing texture coordinates");
        st(i, 0) = cur.number(rest[rest.size() - 2], "texture coordinate");
        st(i, 1) = cur.number(rest[rest.size() - 1], "texture coordinate");
      }
    } else if (has_st) {
      st(i, 0) = cur.number(cur.token(), "texture coordinate");
      st(i, 1) = cur.number(cur.token(), "texture coordinate");
    }
    cur.next_line();
  }
  std::vector<int> tris;
  tris.reserve(3 * static_cast<size_t>(nf));
  std::vector<int> poly;
  for (std::int64_t f = 0; f < nf; ++f) {
    if (!cur.next_content_line())
      cur.fail("truncated file: expected " + std::to_string(nf) + " faces, found " + std::to_string(f));
    const std::int64_t c = cur.integer(cur.token(), "face vertex count");
    if (c < 3) cur.fail("face " + std::to_string(f) + " has " + std::to_string(c) + " vertices (at least 3 needed)");
    if (static_cast<long double>(c) * 2 > static_cast<long double>(detail::bytes_left(cur.position(), data)) + 1)
      cur.fail("face " + std::to_string(f) + " declares " + std::to_string(c) + " vertices, more than the line holds");
    poly.clear();
    for (std::int64_t q = 0; q < c; ++q) {
      const auto tok = cur.token();
      if (tok.empty()) cur.fail("face " + std::to_string(f) + " lists fewer than " + std::to_string(c) + " vertices");
      const std::int64_t v = cur.integer(tok, "vertex index");
      if (v < 0 || v >= nv)
        cur.fail("face " + std::to_string(f) + " refers to vertex " + std::to_string(v) + ", but there are " +
                 std::to_string(nv) + " vertices");
      poly.push_back(static_cast<int>(v));
    }
    for (size_t i = 1; i + 1 < poly.size(); ++i) {
      tris.push_back(poly[0]);
      tris.push_back(poly[i]);
      tris.push_back(poly[i + 1]);
    }
    cur.next_line();  // a face colour may follow; it is ignored
  }
  m.F = Eigen::Map<const RowMatX3i>(tris.data(), static_cast<Eigen::Index>(tris.size() / 3), 3);
  m.source_polygon_count = static_cast<int>(nf);
  if (has_st && m.F.rows() > 0) {
    m.UV = st;
    m.FUV = m.F;
  }
  return m;
}

std::string format_off(const TriMesh& m, const WriteOptions& opt) {
  validate_mesh(m, "mesh to write");
  const bool n = opt.write_normals && m.has_normals();
  const bool c = opt.write_colors && m.has_colors();
  std::string out;
  out.reserve(static_cast<size_t>(m.num_vertices()) * (n ? 110 : 60) + static_cast<size_t>(m.num_faces()) * 24 + 64);
  if (c) out += 'C';
  if (n) out += 'N';
  out += "OFF\n";
  detail::append_int(out, m.num_vertices());
  out += ' ';
  detail::append_int(out, m.num_faces());
  out += " 0\n";
  for (int i = 0; i < m.num_vertices(); ++i) {
    detail::append_point_row(out, m.V, n ? &m.N : nullptr, c ? &m.C : nullptr, i);
    if (c) out += " 255";  // alpha
    out += '\n';
  }
  for (int f = 0; f < m.num_faces(); ++f) {
    out += '3';
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      detail::append_int(out, m.F(f, k));
    }
    out += '\n';
  }
  return out;
}

}  // namespace headforge::io
