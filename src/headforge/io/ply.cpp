#include "headforge/io/ply.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <vector>

#include "headforge/core/errors.h"
#include "headforge/io/number_format.h"
#include "headforge/io/text_cursor.h"

namespace headforge::io {

namespace {

using detail::TextCursor;

enum class Type { I8, U8, I16, U16, I32, U32, F32, F64 };

int type_size(Type t) {
  switch (t) {
    case Type::I8:
    case Type::U8: return 1;
    case Type::I16:
    case Type::U16: return 2;
    case Type::I32:
    case Type::U32:
    case Type::F32: return 4;
    case Type::F64: return 8;
  }
  return 1;
}

bool is_integer_type(Type t) { return t != Type::F32 && t != Type::F64; }

std::optional<Type> type_from_name(std::string_view s) {
  if (s == "char" || s == "int8") return Type::I8;
  if (s == "uchar" || s == "uint8") return Type::U8;
  if (s == "short" || s == "int16") return Type::I16;
  if (s == "ushort" || s == "uint16") return Type::U16;
  if (s == "int" || s == "int32") return Type::I32;
  if (s == "uint" || s == "uint32") return Type::U32;
  if (s == "float" || s == "float32") return Type::F32;
  if (s == "double" || s == "float64") return Type::F64;
  return std::nullopt;
}

/// Scale that maps an integer colour channel to [0,1].
double color_scale(Type t) {
  switch (t) {
    case Type::U16:
    case Type::I16: return 1.0 / 65535.0;
    case Type::F32:
    case Type::F64: return 1.0;
    default: return 1.0 / 255.0;
  }
}

struct Property {
  std::string name;
  bool is_list = false;
  Type type = Type::F32;        // scalar type, or list item type
  Type count_type = Type::U8;   // list count type
};

struct Element {
  std::string name;
  std::int64_t count = 0;
  std::vector<Property> props;
  int header_line = 0;
};

enum class Format { Ascii, BinaryLE, BinaryBE };

struct Header {
  Format format = Format::Ascii;
  std::vector<Element> elements;
  std::string texture_file;
  size_t data_offset = 0;  // first byte after end_header's newline
  int data_line = 0;       // line number of the first data line (ASCII)
};

Header parse_header(std::string_view data, const std::string& name) {
  if (data.empty()) throw InvalidInput(name + ": the file is empty");
  TextCursor cur(data, name, 0);
  Header h;
  {
    const auto magic = cur.token();
    if (magic != "ply") throw InvalidInput(name + ": not a PLY file (it does not start with 'ply')");
    if (!cur.at_eol()) cur.fail("unexpected text after 'ply'");
    cur.next_line();
  }
  bool have_format = false, done = false;
  while (!cur.at_end()) {
    const int line = cur.line();
    const auto kw = cur.token();
    if (kw.empty()) {
      cur.next_line();
      continue;
    }
    if (kw == "format") {
      const auto f = cur.token();
      if (f == "ascii") h.format = Format::Ascii;
      else if (f == "binary_little_endian") h.format = Format::BinaryLE;
      else if (f == "binary_big_endian") h.format = Format::BinaryBE;
      else cur.fail("unsupported PLY format '" + std::string(f.substr(0, 40)) + "'");
      const auto version = cur.token();
      if (version != "1.0" && version != "1") cur.fail("unsupported PLY version '" + std::string(version.substr(0, 40)) + "'");
      have_format = true;
    } else if (kw == "comment" || kw == "obj_info") {
      const auto rest = cur.rest_of_line();
      if (kw == "comment" && rest.substr(0, 11) == "TextureFile") {
        auto tex = rest.substr(11);
        while (!tex.empty() && detail::is_blank(tex.front())) tex.remove_prefix(1);
        h.texture_file = std::string(tex);
      }
    } else if (kw == "element") {
      Element e;
      e.name = std::string(cur.token());
      if (e.name.empty()) cur.fail("element without a name");
      e.count = cur.integer(cur.token(), "element count");
      if (e.count < 0) cur.fail("negative count for element '" + e.name + "'");
      if (e.count > std::numeric_limits<int>::max())
        cur.fail("element '" + e.name + "' declares " + std::to_string(e.count) + " entries, more than supported");
      e.header_line = line;
      h.elements.push_back(std::move(e));
    } else if (kw == "property") {
      if (h.elements.empty()) cur.fail("property before any element");
      Property p;
      auto t = cur.token();
      if (t == "list") {
        p.is_list = true;
        const auto ct = cur.token();
        const auto c = type_from_name(ct);
        if (!c) cur.fail("unsupported property type '" + std::string(ct.substr(0, 40)) + "'");
        if (!is_integer_type(*c)) cur.fail("list count type must be an integer type, not '" + std::string(ct) + "'");
        p.count_type = *c;
        t = cur.token();
      }
      const auto ty = type_from_name(t);
      if (!ty) cur.fail("unsupported property type '" + std::string(t.substr(0, 40)) + "'");
      p.type = *ty;
      p.name = std::string(cur.token());
      if (p.name.empty()) cur.fail("property without a name");
      h.elements.back().props.push_back(std::move(p));
    } else if (kw == "end_header") {
      done = true;
      cur.next_line();
      break;
    } else {
      cur.fail("unknown header keyword '" + std::string(kw.substr(0, 40)) + "'");
    }
    if (!cur.at_eol() && kw != "comment" && kw != "obj_info") cur.fail("unexpected text at the end of the header line");
    cur.next_line();
  }
  if (!done) throw InvalidInput(name + ": truncated PLY header (no end_header)");
  if (!have_format) throw InvalidInput(name + ": PLY header has no format line");
  h.data_offset = static_cast<size_t>(cur.position() - data.data());
  h.data_line = cur.line();

  // Guard against header counts the data cannot hold (before allocating).
  const size_t avail = data.size() - h.data_offset;
  long double need = 0;  // bytes at least needed by all elements
  for (const auto& e : h.elements) {
    long double per = 0;
    for (const auto& p : e.props) {
      per += (h.format == Format::Ascii) ? 2 : type_size(p.is_list ? p.count_type : p.type);
      // a face needs at least three indices
      if (p.is_list && e.name == "face" && (p.name == "vertex_indices" || p.name == "vertex_index"))
        per += (h.format == Format::Ascii) ? 6 : 3 * type_size(p.type);
    }
    const long double n = per * static_cast<long double>(e.count);
    need += n;
    if (need > static_cast<long double>(avail) + 1)
      throw InvalidInput(name + ", line " + std::to_string(e.header_line) +
                         ": truncated file or wrong counts: element '" + e.name + "' declares " +
                         std::to_string(e.count) + " entries, more than the remaining " + std::to_string(avail) +
                         " bytes of data can hold");
  }
  return h;
}

// ---- value sources: ASCII tokens or binary bytes ----

class AsciiSource {
 public:
  AsciiSource(std::string_view data, const Header& h, const std::string& name)
      : cur_(data.substr(h.data_offset), name, 0), line_offset_(h.data_line - 1) {}
  double scalar(Type t) {
    const auto tok = next();
    if (is_integer_type(t)) return static_cast<double>(integer_token(tok, t));
    double v;
    if (!detail::parse_double(tok, v)) fail("'" + std::string(tok.substr(0, 40)) + "' is not a number");
    return v;
  }
  std::int64_t integer(Type t) { return integer_token(next(), t); }
  [[noreturn]] void fail(const std::string& reason) const {
    throw InvalidInput(cur_.name() + ", line " + std::to_string(cur_.line() + line_offset_) + ": " + reason);
  }

 private:
  std::string_view next() {
    const auto tok = cur_.token_any_line();
    if (tok.empty()) fail("truncated file: the data ends before all elements declared in the header were read");
    return tok;
  }
  std::int64_t integer_token(std::string_view tok, Type t) {
    std::int64_t v;
    if (!detail::parse_int(tok, v)) fail("'" + std::string(tok.substr(0, 40)) + "' is not an integer");
    (void)t;
    return v;
  }
  TextCursor cur_;
  int line_offset_;
};

class BinarySource {
 public:
  BinarySource(std::string_view data, const Header& h, const std::string& name)
      : base_(reinterpret_cast<const unsigned char*>(data.data())), size_(data.size()), pos_(h.data_offset),
        swap_(h.format == Format::BinaryBE), name_(name) {}
  double scalar(Type t) {
    if (t == Type::F32) return load<float>(take(type_size(t)));
    if (t == Type::F64) return load<double>(take(type_size(t)));
    // Integers of up to 32 bits are exact in a double.
    return static_cast<double>(integer(t));
  }
  std::int64_t integer(Type t) {
    const unsigned char* p = take(type_size(t));
    switch (t) {
      case Type::I8: return static_cast<std::int8_t>(p[0]);
      case Type::U8: return p[0];
      case Type::I16: return load<std::int16_t>(p);
      case Type::U16: return load<std::uint16_t>(p);
      case Type::I32: return load<std::int32_t>(p);
      case Type::U32: return load<std::uint32_t>(p);
      default: fail("expected an integer value");
    }
  }
  [[noreturn]] void fail(const std::string& reason) const {
    throw InvalidInput(name_ + ", byte " + std::to_string(pos_) + ": " + reason);
  }
  size_t position() const { return pos_; }

 private:
  const unsigned char* take(int n) {
    if (size_ - pos_ < static_cast<size_t>(n))
      fail("truncated file: the data ends before all elements declared in the header were read");
    const unsigned char* p = base_ + pos_;
    pos_ += static_cast<size_t>(n);
    return p;
  }
  template <class T>
  T load(const unsigned char* p) const {
    unsigned char b[sizeof(T)];
    std::memcpy(b, p, sizeof(T));
    if (swap_) std::reverse(b, b + sizeof(T));
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
  }
  const unsigned char* base_;
  size_t size_;
  size_t pos_;
  bool swap_;
  const std::string& name_;
};

// ---- element readers ----

enum class Slot { Skip, X, Y, Z, NX, NY, NZ, R, G, B, U, V, Scalar, SkipList };

template <class Src>
void skip_element(Src& src, const Element& e) {
  if (e.props.empty()) return;
  for (std::int64_t i = 0; i < e.count; ++i)
    for (const auto& p : e.props) {
      if (p.is_list) {
        const std::int64_t n = src.integer(p.count_type);
        if (n < 0) src.fail("negative list length in element '" + e.name + "'");
        for (std::int64_t k = 0; k < n; ++k) src.scalar(p.type);
      } else {
        src.scalar(p.type);
      }
    }
}

struct VertexLayout {
  std::vector<Slot> slots;
  std::vector<int> scalar_index;  // per property: index into scalar names, or -1
  std::vector<double> scale;
  std::vector<std::string> scalar_names;
  bool has_normals = false, has_colors = false, has_uv = false;
};

VertexLayout vertex_layout(const Element& e, const ReadOptions& opt, const std::string& name) {
  VertexLayout L;
  const size_t np = e.props.size();
  L.slots.assign(np, Slot::Skip);
  L.scalar_index.assign(np, -1);
  L.scale.assign(np, 1.0);
  auto find = [&](std::initializer_list<const char*> names) -> int {
    for (const char* n : names)
      for (size_t i = 0; i < np; ++i)
        if (!e.props[i].is_list && e.props[i].name == n) return static_cast<int>(i);
    return -1;
  };
  const int x = find({"x"}), y = find({"y"}), z = find({"z"});
  if (x < 0 || y < 0 || z < 0)
    throw InvalidInput(name + ", line " + std::to_string(e.header_line) +
                       ": the vertex element lacks one of the properties x, y, z");
  L.slots[x] = Slot::X;
  L.slots[y] = Slot::Y;
  L.slots[z] = Slot::Z;
  const int nx = find({"nx"}), ny = find({"ny"}), nz = find({"nz"});
  if (nx >= 0 && ny >= 0 && nz >= 0) {
    L.slots[nx] = Slot::NX;
    L.slots[ny] = Slot::NY;
    L.slots[nz] = Slot::NZ;
    L.has_normals = true;
  }
  const int r = find({"red", "diffuse_red"}), g = find({"green", "diffuse_green"}), b = find({"blue", "diffuse_blue"});
  if (r >= 0 && g >= 0 && b >= 0) {
    L.slots[r] = Slot::R;
    L.slots[g] = Slot::G;
    L.slots[b] = Slot::B;
    L.scale[r] = color_scale(e.props[r].type);
    L.scale[g] = color_scale(e.props[g].type);
    L.scale[b] = color_scale(e.props[b].type);
    L.has_colors = true;
  }
  const std::pair<const char*, const char*> uv_names[] = {
      {"texture_u", "texture_v"}, {"s", "t"}, {"u", "v"}, {"texture_s", "texture_t"}};
  for (const auto& [un, vn] : uv_names) {
    const int u = find({un}), v = find({vn});
    if (u >= 0 && v >= 0) {
      L.slots[u] = Slot::U;
      L.slots[v] = Slot::V;
      L.has_uv = true;
      break;
    }
  }
  for (size_t i = 0; i < np; ++i) {
    if (e.props[i].is_list) {
      L.slots[i] = Slot::SkipList;
    } else if (L.slots[i] == Slot::Skip && opt.keep_scalars) {
      // duplicate names keep the first occurrence
      if (std::find(L.scalar_names.begin(), L.scalar_names.end(), e.props[i].name) != L.scalar_names.end()) continue;
      L.slots[i] = Slot::Scalar;
      L.scalar_index[i] = static_cast<int>(L.scalar_names.size());
      L.scalar_names.push_back(e.props[i].name);
    }
  }
  return L;
}

template <class Src>
void read_vertices(Src& src, const Element& e, const VertexLayout& L, TriMesh& m, RowMatX2d& vuv) {
  const int n = static_cast<int>(e.count);
  m.V.resize(n, 3);
  if (L.has_normals) m.N.resize(n, 3);
  if (L.has_colors) m.C.resize(n, 3);
  if (L.has_uv) vuv.resize(n, 2);
  std::vector<Eigen::VectorXd*> scalars;
  for (const auto& s : L.scalar_names) {
    auto& vec = m.vertex_scalars[s];
    vec.resize(n);
    scalars.push_back(&vec);
  }
  const size_t np = e.props.size();
  for (int i = 0; i < n; ++i) {
    for (size_t k = 0; k < np; ++k) {
      const Property& p = e.props[k];
      if (L.slots[k] == Slot::SkipList) {
        const std::int64_t c = src.integer(p.count_type);
        if (c < 0) src.fail("negative list length in vertex " + std::to_string(i));
        for (std::int64_t q = 0; q < c; ++q) src.scalar(p.type);
        continue;
      }
      const double v = src.scalar(p.type);
      switch (L.slots[k]) {
        case Slot::X: m.V(i, 0) = v; break;
        case Slot::Y: m.V(i, 1) = v; break;
        case Slot::Z: m.V(i, 2) = v; break;
        case Slot::NX: m.N(i, 0) = v; break;
        case Slot::NY: m.N(i, 1) = v; break;
        case Slot::NZ: m.N(i, 2) = v; break;
        case Slot::R: m.C(i, 0) = v * L.scale[k]; break;
        case Slot::G: m.C(i, 1) = v * L.scale[k]; break;
        case Slot::B: m.C(i, 2) = v * L.scale[k]; break;
        case Slot::U: vuv(i, 0) = v; break;
        case Slot::V: vuv(i, 1) = v; break;
        case Slot::Scalar: (*scalars[L.scalar_index[k]])(i) = v; break;
        default: break;
      }
    }
    if (!std::isfinite(m.V(i, 0)) || !std::isfinite(m.V(i, 1)) || !std::isfinite(m.V(i, 2)))
      src.fail("vertex " + std::to_string(i) + " has a non-finite coordinate");
  }
}

struct FaceData {
  std::vector<int> tris;     // 3 per triangle
  std::vector<double> uv;    // 2 per UV entry
  std::vector<int> tri_uv;   // 3 per triangle (only when a texcoord list exists)
  int polygons = 0;
  bool has_texcoord = false;
};

template <class Src>
void read_faces(Src& src, const Element& e, int num_vertices, bool vertices_known, FaceData& out) {
  const size_t np = e.props.size();
  int idx_prop = -1, tc_prop = -1;
  for (size_t k = 0; k < np; ++k) {
    const auto& p = e.props[k];
    if (p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index") && idx_prop < 0) {
      if (!is_integer_type(p.type))
        src.fail("the face vertex index list has a non-integer item type");
      idx_prop = static_cast<int>(k);
    } else if (p.is_list && p.name == "texcoord" && tc_prop < 0) {
      tc_prop = static_cast<int>(k);
    }
  }
  if (idx_prop < 0)
    throw InvalidInput("face element (header line " + std::to_string(e.header_line) +
                       ") has no vertex_indices list property");
  out.has_texcoord = tc_prop >= 0;
  out.tris.reserve(3 * static_cast<size_t>(e.count));
  std::vector<int> poly;
  std::vector<double> tc;
  int zero_uv = -1;  // shared (0,0) entry for faces whose texcoord list is empty
  for (std::int64_t f = 0; f < e.count; ++f) {
    poly.clear();
    tc.clear();
    for (size_t k = 0; k < np; ++k) {
      const Property& p = e.props[k];
      if (!p.is_list) {
        src.scalar(p.type);
        continue;
      }
      const std::int64_t c = src.integer(p.count_type);
      if (c < 0) src.fail("negative list length in face " + std::to_string(f));
      if (static_cast<int>(k) == idx_prop) {
        if (c < 3) src.fail("face " + std::to_string(f) + " has " + std::to_string(c) + " vertices (at least 3 needed)");
        for (std::int64_t q = 0; q < c; ++q) {
          const std::int64_t v = src.integer(p.type);
          if (v < 0 || (vertices_known && v >= num_vertices) || v > std::numeric_limits<int>::max())
            src.fail("face " + std::to_string(f) + " refers to vertex " + std::to_string(v) + ", but there are " +
                     std::to_string(num_vertices) + " vertices");
          poly.push_back(static_cast<int>(v));
        }
      } else if (static_cast<int>(k) == tc_prop) {
        for (std::int64_t q = 0; q < c; ++q) tc.push_back(src.scalar(p.type));
      } else {
        for (std::int64_t q = 0; q < c; ++q) src.scalar(p.type);
      }
    }
    const int n = static_cast<int>(poly.size());
    ++out.polygons;
    for (int i = 1; i + 1 < n; ++i) {
      out.tris.push_back(poly[0]);
      out.tris.push_back(poly[i]);
      out.tris.push_back(poly[i + 1]);
    }
    if (out.has_texcoord) {
      int base;
      if (tc.empty()) {
        if (zero_uv < 0) {
          zero_uv = static_cast<int>(out.uv.size() / 2);
          out.uv.push_back(0.0);
          out.uv.push_back(0.0);
        }
        for (int i = 1; i + 1 < n; ++i) {
          out.tri_uv.push_back(zero_uv);
          out.tri_uv.push_back(zero_uv);
          out.tri_uv.push_back(zero_uv);
        }
        continue;
      }
      if (tc.size() != 2 * poly.size())
        src.fail("face " + std::to_string(f) + " has " + std::to_string(tc.size()) + " texcoord values for " +
                 std::to_string(n) + " corners");
      base = static_cast<int>(out.uv.size() / 2);
      out.uv.insert(out.uv.end(), tc.begin(), tc.end());
      for (int i = 1; i + 1 < n; ++i) {
        out.tri_uv.push_back(base);
        out.tri_uv.push_back(base + i);
        out.tri_uv.push_back(base + i + 1);
      }
    }
  }
}

template <class Src>
TriMesh read_body(Src& src, const Header& h, const std::string& name, const ReadOptions& opt) {
  TriMesh m;
  RowMatX2d vuv;
  FaceData faces;
  bool have_vertices = false, have_faces = false;
  for (const auto& e : h.elements) {
    if (e.name == "vertex" && !have_vertices) {
      const VertexLayout L = vertex_layout(e, opt, name);
      read_vertices(src, e, L, m, vuv);
      have_vertices = true;
    } else if (e.name == "face" && !have_faces) {
      read_faces(src, e, static_cast<int>(m.V.rows()), have_vertices, faces);
      have_faces = true;
    } else {
      skip_element(src, e);
    }
  }
  if (!have_vertices) throw InvalidInput(name + ": the PLY file has no vertex element");
  m.F = Eigen::Map<const RowMatX3i>(faces.tris.data(), static_cast<Eigen::Index>(faces.tris.size() / 3), 3);
  m.source_polygon_count = faces.polygons;
  if (faces.has_texcoord && m.F.rows() > 0) {
    m.UV = Eigen::Map<const RowMatX2d>(faces.uv.data(), static_cast<Eigen::Index>(faces.uv.size() / 2), 2);
    m.FUV = Eigen::Map<const RowMatX3i>(faces.tri_uv.data(), static_cast<Eigen::Index>(faces.tri_uv.size() / 3), 3);
  } else if (vuv.rows() > 0) {
    m.UV = vuv;
    m.FUV = m.F;
  }
  m.texture_file = h.texture_file;
  validate_mesh(m, name);  // faces read before the vertex element are checked here
  return m;
}

// ---- writer ----

class ByteWriter {
 public:
  explicit ByteWriter(std::string& out) : out_(out) {}
  template <class T>
  void put(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (!little_endian()) std::reverse(b, b + sizeof(T));
    out_.append(b, sizeof(T));
  }

 private:
  static bool little_endian() {
    const std::uint16_t one = 1;
    unsigned char c;
    std::memcpy(&c, &one, 1);
    return c == 1;
  }
  std::string& out_;
};

/// Double to float without undefined behaviour for values beyond float range
/// (they saturate to ±max float; NaN stays NaN).
float to_float(double v) {
  constexpr double lim = std::numeric_limits<float>::max();
  if (v > lim) return std::numeric_limits<float>::max();
  if (v < -lim) return -std::numeric_limits<float>::max();
  return static_cast<float>(v);
}

unsigned char to_u8(double c) { return static_cast<unsigned char>(detail::color_channel_to_byte(c)); }

/// Per-vertex UVs if every corner of each vertex uses the same UV value.
bool per_vertex_uv(const TriMesh& m, RowMatX2d& vuv) {
  const int nv = m.num_vertices();
  vuv.setZero(nv, 2);
  std::vector<int> first(nv, -1);
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int v = m.F(f, k), t = m.FUV(f, k);
      if (first[v] < 0) {
        first[v] = t;
        vuv.row(v) = m.UV.row(t);
      } else if (first[v] != t && m.UV.row(first[v]) != m.UV.row(t)) {
        return false;
      }
    }
  return true;
}

std::string format_vertices_and_faces(const RowMatX3d& V, const RowMatX3d* N, const RowMatX3d* C,
                                      const std::map<std::string, Eigen::VectorXd>* scalars, const RowMatX3i* F,
                                      const RowMatX2d* vuv, const TriMesh* wedge_uv_mesh,
                                      const std::string& texture_file) {
  const Eigen::Index nv = V.rows();
  std::string out;
  out += "ply\nformat binary_little_endian 1.0\ncomment written by headforge\n";
  if (!texture_file.empty()) out += "comment TextureFile " + texture_file + "\n";
  out += "element vertex " + std::to_string(nv) + "\n";
  out += "property double x\nproperty double y\nproperty double z\n";
  if (N) out += "property float nx\nproperty float ny\nproperty float nz\n";
  if (C) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (vuv) out += "property float texture_u\nproperty float texture_v\n";
  std::vector<const Eigen::VectorXd*> sc;
  if (scalars)
    for (const auto& [name, vec] : *scalars) {
      if (vec.size() != nv) continue;
      if (name.empty() || name.find_first_of(" \t\r\n") != std::string::npos) continue;
      out += "property double " + name + "\n";
      sc.push_back(&vec);
    }
  if (F) {
    out += "element face " + std::to_string(F->rows()) + "\n";
    out += "property list uchar int vertex_indices\n";
    if (wedge_uv_mesh) out += "property list uchar float texcoord\n";
  }
  out += "end_header\n";
  size_t per_vertex = 24 + (N ? 12 : 0) + (C ? 3 : 0) + (vuv ? 8 : 0) + 8 * sc.size();
  size_t per_face = wedge_uv_mesh ? 1 + 12 + 1 + 24 : 13;
  out.reserve(out.size() + per_vertex * static_cast<size_t>(nv) + (F ? per_face * static_cast<size_t>(F->rows()) : 0));
  ByteWriter w(out);
  for (Eigen::Index i = 0; i < nv; ++i) {
    w.put<double>(V(i, 0));
    w.put<double>(V(i, 1));
    w.put<double>(V(i, 2));
    if (N)
      for (int k = 0; k < 3; ++k) w.put<float>(to_float((*N)(i, k)));
    if (C)
      for (int k = 0; k < 3; ++k) w.put<unsigned char>(to_u8((*C)(i, k)));
    if (vuv)
      for (int k = 0; k < 2; ++k) w.put<float>(to_float((*vuv)(i, k)));
    for (const auto* s : sc) w.put<double>((*s)(i));
  }
  if (F)
    for (Eigen::Index f = 0; f < F->rows(); ++f) {
      w.put<unsigned char>(3);
      for (int k = 0; k < 3; ++k) w.put<std::int32_t>((*F)(f, k));
      if (wedge_uv_mesh) {
        w.put<unsigned char>(6);
        for (int k = 0; k < 3; ++k) {
          const int t = wedge_uv_mesh->FUV(f, k);
          w.put<float>(to_float(wedge_uv_mesh->UV(t, 0)));
          w.put<float>(to_float(wedge_uv_mesh->UV(t, 1)));
        }
      }
    }
  return out;
}

}  // namespace

TriMesh parse_ply(std::string_view data, const std::string& name, const ReadOptions& options) {
  const Header h = parse_header(data, name);
  try {
    if (h.format == Format::Ascii) {
      AsciiSource src(data, h, name);
      return read_body(src, h, name, options);
    }
    BinarySource src(data, h, name);
    return read_body(src, h, name, options);
  } catch (const InvalidInput& e) {
    const std::string msg = e.what();
    if (msg.rfind(name, 0) == 0) throw;
    throw InvalidInput(name + ": " + msg);
  }
}

std::string format_ply(const TriMesh& m, const WriteOptions& opt) {
  validate_mesh(m, "mesh to write");
  const RowMatX3d* N = (opt.write_normals && m.has_normals()) ? &m.N : nullptr;
  const RowMatX3d* C = (opt.write_colors && m.has_colors()) ? &m.C : nullptr;
  RowMatX2d vuv;
  const RowMatX2d* vuv_ptr = nullptr;
  const TriMesh* wedge = nullptr;
  if (opt.write_texcoords && m.has_texcoords()) {
    for (int f = 0; f < m.num_faces(); ++f)
      for (int k = 0; k < 3; ++k)
        if (m.FUV(f, k) < 0 || m.FUV(f, k) >= m.UV.rows())
          throw InvalidInput("mesh to write: face " + std::to_string(f) + " refers to texture coordinate " +
                             std::to_string(m.FUV(f, k)) + " of " + std::to_string(m.UV.rows()));
    if (per_vertex_uv(m, vuv)) vuv_ptr = &vuv;
    else wedge = &m;
  }
  const RowMatX3i* F = m.num_faces() > 0 ? &m.F : nullptr;
  return format_vertices_and_faces(m.V, N, C, opt.write_scalars ? &m.vertex_scalars : nullptr, F, vuv_ptr, wedge,
                                   m.texture_file);
}

std::string format_ply(const PointCloud& c, const WriteOptions& opt) {
  for (int i = 0; i < c.size(); ++i)
    if (!c.P.row(i).allFinite())
      throw InvalidInput("point cloud to write: point " + std::to_string(i) + " has a non-finite coordinate");
  const RowMatX3d* N = (opt.write_normals && c.has_normals()) ? &c.N : nullptr;
  const RowMatX3d* C = (opt.write_colors && c.has_colors()) ? &c.C : nullptr;
  return format_vertices_and_faces(c.P, N, C, opt.write_scalars ? &c.scalars : nullptr, nullptr, nullptr, nullptr,
                                   "");
}

}  // namespace headforge::io
