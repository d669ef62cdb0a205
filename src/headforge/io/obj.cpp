#include "headforge/io/obj.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

#include "headforge/core/errors.h"
#include "headforge/io/number_format.h"
#include "headforge/io/text_cursor.h"

namespace headforge::io {

namespace {

using detail::TextCursor;

struct Counts {
  std::int64_t v = 0, vt = 0, vn = 0, f = 0;
};

/// Counts statements up front so that indices can be checked (with their line)
/// as they are read and arrays reserved once.
Counts count_statements(std::string_view data) {
  Counts c;
  const char* p = data.data();
  const char* end = p + data.size();
  while (p < end) {
    while (p < end && detail::is_blank(*p)) ++p;
    if (end - p >= 2) {
      if (p[0] == 'v') {
        if (detail::is_blank(p[1])) ++c.v;
        else if (p[1] == 't' && end - p >= 3 && detail::is_blank(p[2])) ++c.vt;
        else if (p[1] == 'n' && end - p >= 3 && detail::is_blank(p[2])) ++c.vn;
      } else if (p[0] == 'f' && detail::is_blank(p[1])) {
        ++c.f;
      }
    }
    const void* nl = std::memchr(p, '\n', static_cast<size_t>(end - p));
    if (!nl) break;
    p = static_cast<const char*>(nl) + 1;
  }
  return c;
}

/// Parses an index at [p, e); advances p. Returns false if no integer is there.
bool take_index(const char*& p, const char* e, std::int64_t& out) {
  const auto r = std::from_chars(p, e, out);
  if (r.ec != std::errc()) return false;
  p = r.ptr;
  return true;
}

}  // namespace

ObjData parse_obj(std::string_view data, const std::string& name, const ReadOptions& /*options*/) {
  if (data.empty()) throw InvalidInput(name + ": the file is empty");
  const Counts total = count_statements(data);
  if (total.v > std::numeric_limits<int>::max() || total.vt > std::numeric_limits<int>::max() ||
      total.vn > std::numeric_limits<int>::max())
    throw InvalidInput(name + ": too many vertices for this reader");
  std::vector<double> pos, col, uv, nrm;
  pos.reserve(3 * static_cast<size_t>(total.v));
  uv.reserve(2 * static_cast<size_t>(total.vt));
  nrm.reserve(3 * static_cast<size_t>(total.vn));
  std::vector<int> F, FT, FN;  // 3 per triangle; -1 = no vt / vn
  F.reserve(3 * static_cast<size_t>(total.f));
  FT.reserve(3 * static_cast<size_t>(total.f));
  FN.reserve(3 * static_cast<size_t>(total.f));
  std::int64_t colored = 0;
  double max_color = 0.0;
  int polygons = 0;
  bool any_vt = false, any_vn = false, missing_vt = false, missing_vn = false;
  ObjData out;
  std::string current_material;
  bool material_recorded = true;

  TextCursor cur(data, name, '#');
  std::vector<int> pv, pt, pn;
  while (cur.next_content_line()) {
    const auto kw = cur.token();
    if (kw == "v") {
      double x[7];
      int n = 0;
      for (std::string_view t = cur.token(); !t.empty() && n < 7; t = cur.token()) x[n++] = cur.number(t, "vertex value");
      if (n < 3) cur.fail("a vertex needs 3 coordinates, found " + std::to_string(n));
      if (!std::isfinite(x[0]) || !std::isfinite(x[1]) || !std::isfinite(x[2]))
        cur.fail("vertex " + std::to_string(pos.size() / 3) + " has a non-finite coordinate");
      pos.insert(pos.end(), x, x + 3);
      if (n >= 6) {
        ++colored;
        col.insert(col.end(), x + 3, x + 6);
        for (int k = 3; k < 6; ++k) max_color = std::max(max_color, x[k]);
      }
    } else if (kw == "vt") {
      double u = cur.number(cur.token(), "texture coordinate"), v = 0.0;
      const auto t = cur.token();
      if (!t.empty()) v = cur.number(t, "texture coordinate");
      uv.push_back(u);
      uv.push_back(v);
    } else if (kw == "vn") {
      for (int k = 0; k < 3; ++k) nrm.push_back(cur.number(cur.token(), "normal component"));
    } else if (kw == "f") {
      pv.clear();
      pt.clear();
      pn.clear();
      const auto nv = static_cast<std::int64_t>(pos.size() / 3), nt = static_cast<std::int64_t>(uv.size() / 2),
                 nn = static_cast<std::int64_t>(nrm.size() / 3);
      auto resolve = [&](std::int64_t i, std::int64_t seen, std::int64_t all, const char* what) -> int {
        std::int64_t r;
        if (i > 0) r = i - 1;
        else if (i < 0) r = seen + i;
        else cur.fail(std::string("index 0 is not valid for ") + what + " (OBJ indices start at 1)");
        if (r < 0 || r >= (i > 0 ? all : seen))
          cur.fail(std::string("face refers to ") + what + " " + std::to_string(i) + ", but there are " +
                   std::to_string(i > 0 ? all : seen));
        return static_cast<int>(r);
      };
      for (std::string_view t = cur.token(); !t.empty(); t = cur.token()) {
        const char* p = t.data();
        const char* e = p + t.size();
        std::int64_t iv, it = 0, in = 0;
        if (!take_index(p, e, iv)) cur.fail("bad face corner '" + std::string(t.substr(0, 40)) + "'");
        if (p < e && *p == '/') {
          ++p;
          if (p < e && *p != '/' && !take_index(p, e, it)) cur.fail("bad face corner '" + std::string(t.substr(0, 40)) + "'");
          if (p < e && *p == '/') {
            ++p;
            if (!take_index(p, e, in)) cur.fail("bad face corner '" + std::string(t.substr(0, 40)) + "'");
          }
        }
        if (p != e) cur.fail("bad face corner '" + std::string(t.substr(0, 40)) + "'");
        pv.push_back(resolve(iv, nv, total.v, "vertex"));
        pt.push_back(it != 0 ? resolve(it, nt, total.vt, "texture coordinate") : -1);
        pn.push_back(in != 0 ? resolve(in, nn, total.vn, "normal") : -1);
      }
      if (pv.size() < 3) cur.fail("a face needs at least 3 vertices, found " + std::to_string(pv.size()));
      ++polygons;
      for (size_t i = 1; i + 1 < pv.size(); ++i) {
        const size_t c[3] = {0, i, i + 1};
        for (size_t k : c) {
          F.push_back(pv[k]);
          FT.push_back(pt[k]);
          FN.push_back(pn[k]);
          (pt[k] >= 0 ? any_vt : missing_vt) = true;
          (pn[k] >= 0 ? any_vn : missing_vn) = true;
        }
      }
      if (!material_recorded) {
        bool seen = false;
        for (const auto& m : out.used_materials) seen = seen || m == current_material;
        if (!seen) out.used_materials.push_back(current_material);
        material_recorded = true;
      }
    } else if (kw == "usemtl") {
      current_material = std::string(cur.rest_of_line());
      material_recorded = current_material.empty();
    } else if (kw == "mtllib") {
      const auto rest = cur.rest_of_line();
      if (!rest.empty()) out.mtllibs.emplace_back(rest);
    }
    cur.next_line();
  }

  TriMesh& m = out.mesh;
  const auto nv = static_cast<Eigen::Index>(pos.size() / 3);
  if (nv == 0) throw InvalidInput(name + ": the file has no vertices");
  // Positive indices were checked against the statement counts of the
  // pre-pass; make sure those agree with what was read.
  for (size_t c = 0; c < F.size(); ++c)
    if (F[c] >= nv || FT[c] >= static_cast<int>(uv.size() / 2) || FN[c] >= static_cast<int>(nrm.size() / 3))
      throw InvalidInput(name + ": a face refers to an element that the file does not define");
  m.V = Eigen::Map<const RowMatX3d>(pos.data(), nv, 3);
  const auto nf = static_cast<Eigen::Index>(F.size() / 3);
  m.F = Eigen::Map<const RowMatX3i>(F.data(), nf, 3);
  m.source_polygon_count = polygons;
  if (colored == nv) {
    m.C = Eigen::Map<const RowMatX3d>(col.data(), nv, 3);
    if (max_color > 1.0) m.C /= 255.0;
  }
  if (any_vt) {
    if (missing_vt) {
      const int zero = static_cast<int>(uv.size() / 2);
      uv.push_back(0.0);
      uv.push_back(0.0);
      for (int& t : FT)
        if (t < 0) t = zero;
    }
    m.UV = Eigen::Map<const RowMatX2d>(uv.data(), static_cast<Eigen::Index>(uv.size() / 2), 2);
    m.FUV = Eigen::Map<const RowMatX3i>(FT.data(), nf, 3);
  }
  if (any_vn && !missing_vn) {
    m.N = RowMatX3d::Zero(nv, 3);
    std::vector<int> first(nv, -1);
    std::vector<char> mixed(nv, 0);
    for (size_t c = 0; c < F.size(); ++c) {
      const int v = F[c], n = FN[c];
      if (first[v] < 0) first[v] = n;
      else if (first[v] != n) mixed[v] = 1;
    }
    for (Eigen::Index v = 0; v < nv; ++v)
      if (first[v] >= 0) m.N.row(v) << nrm[3 * first[v]], nrm[3 * first[v] + 1], nrm[3 * first[v] + 2];
    // Vertices on a normal seam: normalised sum of the distinct normals.
    std::vector<std::vector<int>> distinct;
    for (size_t c = 0; c < F.size(); ++c) {
      const int v = F[c];
      if (!mixed[v]) continue;
      if (distinct.empty()) distinct.resize(nv);
      auto& d = distinct[v];
      if (std::find(d.begin(), d.end(), FN[c]) == d.end()) d.push_back(FN[c]);
    }
    if (!distinct.empty())
      for (Eigen::Index v = 0; v < nv; ++v) {
        if (!mixed[v]) continue;
        Eigen::Vector3d s = Eigen::Vector3d::Zero();
        for (int n : distinct[v]) s += Eigen::Vector3d(nrm[3 * n], nrm[3 * n + 1], nrm[3 * n + 2]);
        const double len = s.norm();
        if (len > 0) m.N.row(v) = (s / len).transpose();
        else m.N.row(v).setZero();
      }
  } else if (nf == 0 && static_cast<Eigen::Index>(nrm.size() / 3) == nv) {
    m.N = Eigen::Map<const RowMatX3d>(nrm.data(), nv, 3);
  }
  return out;
}

std::vector<MtlMaterial> parse_mtl(std::string_view data) {
  std::vector<MtlMaterial> mats;
  TextCursor cur(data, "mtl", '#');
  while (cur.next_content_line()) {
    const auto kw = cur.token();
    if (kw == "newmtl") {
      mats.push_back({std::string(cur.rest_of_line()), {}});
    } else if (kw == "map_Kd" && !mats.empty()) {
      // options: -blendu/-blendv/-cc/-clamp on|off, -bm/-boost/-texres x,
      // -mm base gain, -o/-s/-t u [v [w]], -imfchan c
      std::string_view rest = cur.rest_of_line();
      TextCursor opt(rest, "mtl", 0);
      for (;;) {
        const char* before = opt.position();
        const auto t = opt.token();
        if (t.empty()) {
          rest = {};
          break;
        }
        if (t.size() < 2 || t[0] != '-') {
          rest = std::string_view(before, static_cast<size_t>(rest.data() + rest.size() - before));
          while (!rest.empty() && detail::is_blank(rest.front())) rest.remove_prefix(1);
          break;
        }
        int args = 1;
        if (t == "-mm") args = 2;
        if (t == "-o" || t == "-s" || t == "-t") {
          args = 0;
          for (int k = 0; k < 3; ++k) {
            const char* save = opt.position();
            double d;
            const auto a = opt.token();
            if (a.empty() || !detail::parse_double(a, d)) {
              // not a number: put it back (it is the file name or the next option)
              opt = TextCursor(std::string_view(save, static_cast<size_t>(rest.data() + rest.size() - save)), "mtl", 0);
              break;
            }
          }
        }
        for (int k = 0; k < args; ++k) opt.token();
      }
      mats.back().diffuse_map = std::string(rest);
    }
    cur.next_line();
  }
  return mats;
}

std::string choose_texture(const std::vector<std::string>& used, const std::vector<MtlMaterial>& mats) {
  for (const auto& u : used)
    for (const auto& m : mats)
      if (m.name == u && !m.diffuse_map.empty()) return m.diffuse_map;
  if (used.empty())
    for (const auto& m : mats)
      if (!m.diffuse_map.empty()) return m.diffuse_map;
  return {};
}

std::string format_obj(const TriMesh& m, const std::string& mtl_file_name, const WriteOptions& opt) {
  validate_mesh(m, "mesh to write");
  const bool n = opt.write_normals && m.has_normals();
  const bool c = opt.write_colors && m.has_colors();
  const bool t = opt.write_texcoords && m.has_texcoords();
  if (t)
    for (int f = 0; f < m.num_faces(); ++f)
      for (int k = 0; k < 3; ++k)
        if (m.FUV(f, k) < 0 || m.FUV(f, k) >= m.UV.rows())
          throw InvalidInput("mesh to write: face " + std::to_string(f) + " refers to texture coordinate " +
                             std::to_string(m.FUV(f, k)) + " of " + std::to_string(m.UV.rows()));
  std::string out;
  out.reserve(static_cast<size_t>(m.num_vertices()) * (60 + (n ? 60 : 0) + (c ? 60 : 0)) +
              static_cast<size_t>(m.UV.rows()) * 40 + static_cast<size_t>(m.num_faces()) * 40 + 128);
  out += "# written by headforge\n";
  if (!mtl_file_name.empty()) out += "mtllib " + mtl_file_name + "\n";
  for (int i = 0; i < m.num_vertices(); ++i) {
    out += 'v';
    detail::append_row3(out, m.V, i);
    if (c) detail::append_row3(out, m.C, i);
    out += '\n';
  }
  if (t)
    for (Eigen::Index i = 0; i < m.UV.rows(); ++i) {
      out += "vt ";
      detail::append_double(out, m.UV(i, 0));
      out += ' ';
      detail::append_double(out, m.UV(i, 1));
      out += '\n';
    }
  if (n)
    for (int i = 0; i < m.num_vertices(); ++i) {
      out += "vn";
      detail::append_row3(out, m.N, i);
      out += '\n';
    }
  if (!mtl_file_name.empty() && m.num_faces() > 0) out += "usemtl " + opt.material_name + "\n";
  for (int f = 0; f < m.num_faces(); ++f) {
    out += 'f';
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      detail::append_int(out, m.F(f, k) + 1);
      if (t || n) {
        out += '/';
        if (t) detail::append_int(out, m.FUV(f, k) + 1);
        if (n) {
          out += '/';
          detail::append_int(out, m.F(f, k) + 1);
        }
      }
    }
    out += '\n';
  }
  return out;
}

std::string format_mtl(const TriMesh& m, const WriteOptions& opt) {
  std::string out = "# written by headforge\nnewmtl " + opt.material_name + "\n";
  out += "Ka 1 1 1\nKd 1 1 1\nKs 0 0 0\nNs 10\nd 1\nillum 1\n";
  if (!m.texture_file.empty()) out += "map_Kd " + m.texture_file + "\n";
  return out;
}

}  // namespace headforge::io
