// INRIMAGE-4 volumes: a text header of 256·n bytes ("#INRIMAGE-4#{" ...
// "##}" padded with newlines) followed by raw voxels, x fastest. Header keys
// used: XDIM YDIM ZDIM VDIM TYPE (float | unsigned fixed | signed fixed)
// PIXSIZE ("32 bits") CPU (decm/alpha/pc little endian; sun/sgi big endian)
// VX VY VZ (voxel size). Gzip-compressed files (.inr.gz) are read through zlib.
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <type_traits>

#include "headforge/core/errors.h"
#include "headforge/io/volume_io.h"

namespace headforge::io::detail {

namespace {

struct GzFile {
  gzFile f = nullptr;
  explicit GzFile(const std::filesystem::path& p) : f(gzopen(p.string().c_str(), "rb")) {}
  ~GzFile() {
    if (f) gzclose(f);
  }
  GzFile(const GzFile&) = delete;
  GzFile& operator=(const GzFile&) = delete;
  // Reads exactly n bytes; false on a short read.
  bool read(void* dst, std::size_t n) {
    auto* out = static_cast<char*>(dst);
    while (n > 0) {
      const unsigned chunk = static_cast<unsigned>(std::min<std::size_t>(n, 1u << 30));
      const int got = gzread(f, out, chunk);
      if (got <= 0) return false;
      out += got;
      n -= static_cast<std::size_t>(got);
    }
    return true;
  }
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  const auto e = s.find_last_not_of(" \t\r");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

bool host_little_endian() {
  const std::uint16_t x = 1;
  unsigned char c;
  std::memcpy(&c, &x, 1);
  return c == 1;
}

template <typename T>
void convert(const std::vector<unsigned char>& raw, bool swap, std::vector<float>& out) {
  const std::size_t n = raw.size() / sizeof(T);
  out.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, raw.data() + i * sizeof(T), sizeof(T));
    if (swap)
      for (std::size_t a = 0; a < sizeof(T) / 2; ++a) std::swap(b[a], b[sizeof(T) - 1 - a]);
    T v;
    std::memcpy(&v, b, sizeof(T));
    out[i] = static_cast<float>(v);
  }
}

}  // namespace

Volume read_inr(const std::filesystem::path& path) {
  const std::string name = path.string();
  if (!std::filesystem::exists(path)) throw IoError(name + ": file not found");
  GzFile file(path);
  if (!file.f) throw IoError(name + ": cannot open the file");

  std::string header(256, '\0');
  if (!file.read(header.data(), 256)) throw InvalidInput(name + ": too short for an INRIMAGE-4 header");
  if (header.compare(0, 12, "#INRIMAGE-4#") != 0) throw InvalidInput(name + ": not an INRIMAGE-4 file (bad magic)");
  // The header grows in 256-byte blocks until it contains the end marker.
  while (header.find("##}") == std::string::npos) {
    if (header.size() > 64 * 256) throw InvalidInput(name + ": INRIMAGE-4 header has no end marker");
    std::string block(256, '\0');
    if (!file.read(block.data(), 256)) throw InvalidInput(name + ": INRIMAGE-4 header is truncated");
    header += block;
  }
  std::map<std::string, std::string> keys;
  std::istringstream lines(header.substr(0, header.find("##}")));
  for (std::string line; std::getline(lines, line);) {
    const auto eq = line.find('=');
    if (eq == std::string::npos || line[0] == '#') continue;
    keys[trim(line.substr(0, eq))] = trim(line.substr(eq + 1));
  }
  // A header key's value as a number of fallback's type (int or double);
  // fallback when the key is absent.
  auto get = [&](const char* key, auto fallback) -> decltype(fallback) {
    auto it = keys.find(key);
    if (it == keys.end()) return fallback;
    try {
      if constexpr (std::is_same_v<decltype(fallback), int>) return std::stoi(it->second);
      else return std::stod(it->second);
    } catch (const std::exception&) {
      throw InvalidInput(name + ": INRIMAGE-4 header key " + key + " is not a number");
    }
  };

  Volume vol;
  vol.dims = {get("XDIM", 0), get("YDIM", 0), get("ZDIM", 1)};
  if (vol.dims[0] <= 0 || vol.dims[1] <= 0 || vol.dims[2] <= 0)
    throw InvalidInput(name + ": the volume is empty or its size is missing from the header");
  if (get("VDIM", 1) != 1)
    throw InvalidInput(name + ": vector-valued INRIMAGE-4 images (VDIM > 1) are not supported");
  vol.spacing = Eigen::Vector3d(get("VX", 1.0), get("VY", 1.0), get("VZ", 1.0));

  const std::string type = keys.count("TYPE") ? keys["TYPE"] : "";
  const std::string pixsize = keys.count("PIXSIZE") ? keys["PIXSIZE"] : "";
  const int bits = pixsize.empty() ? 0 : std::atoi(pixsize.c_str());
  const std::string cpu = keys.count("CPU") ? keys["CPU"] : "decm";
  const bool file_little = !(cpu == "sun" || cpu == "sgi");
  const bool swap = file_little != host_little_endian();

  int bytes = 0;
  if (type == "float" && bits == 32) {
    vol.source_type = VoxelType::Float32;
    bytes = 4;
  } else if (type == "float" && bits == 64) {
    vol.source_type = VoxelType::Float64;
    bytes = 8;
  } else if (type == "unsigned fixed" && (bits == 8 || bits == 16 || bits == 32)) {
    vol.source_type = bits == 8 ? VoxelType::UInt8 : bits == 16 ? VoxelType::UInt16 : VoxelType::UInt32;
    bytes = bits / 8;
  } else if (type == "signed fixed" && (bits == 8 || bits == 16 || bits == 32)) {
    vol.source_type = bits == 8 ? VoxelType::Int8 : bits == 16 ? VoxelType::Int16 : VoxelType::Int32;
    bytes = bits / 8;
  } else {
    throw InvalidInput(name + ": unsupported INRIMAGE-4 pixel type '" + type + "' with PIXSIZE '" + pixsize + "'");
  }
  std::vector<unsigned char> raw(vol.num_voxels() * static_cast<std::size_t>(bytes));
  if (!file.read(raw.data(), raw.size()))
    throw InvalidInput(name + ": the voxel data is shorter than the header's size " + std::to_string(vol.dims[0]) +
                       " x " + std::to_string(vol.dims[1]) + " x " + std::to_string(vol.dims[2]));
  switch (vol.source_type) {
    case VoxelType::Float32: convert<float>(raw, swap, vol.data); break;
    case VoxelType::Float64: convert<double>(raw, swap, vol.data); break;
    case VoxelType::UInt8: convert<std::uint8_t>(raw, swap, vol.data); break;
    case VoxelType::Int8: convert<std::int8_t>(raw, swap, vol.data); break;
    case VoxelType::UInt16: convert<std::uint16_t>(raw, swap, vol.data); break;
    case VoxelType::Int16: convert<std::int16_t>(raw, swap, vol.data); break;
    case VoxelType::UInt32: convert<std::uint32_t>(raw, swap, vol.data); break;
    case VoxelType::Int32: convert<std::int32_t>(raw, swap, vol.data); break;
  }
  validate_volume(vol, name);
  return vol;
}

void write_inr(const Volume& volume, const std::filesystem::path& path) {
  validate_volume(volume, path.string());
  std::ostringstream h;
  h << "#INRIMAGE-4#{\n"
    << "XDIM=" << volume.dims[0] << "\nYDIM=" << volume.dims[1] << "\nZDIM=" << volume.dims[2] << "\nVDIM=1\n"
    << "TYPE=float\nPIXSIZE=32 bits\nCPU=" << (host_little_endian() ? "decm" : "sun") << "\n";
  h.precision(9);
  h << "VX=" << volume.spacing[0] << "\nVY=" << volume.spacing[1] << "\nVZ=" << volume.spacing[2] << "\n";
  std::string header = h.str();
  const std::string end = "##}\n";
  std::size_t total = header.size() + end.size();
  total = (total + 255) / 256 * 256;
  header += std::string(total - header.size() - end.size(), '\n') + end;

  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw IoError(path.string() + ": cannot open the file for writing");
  out.write(header.data(), static_cast<std::streamsize>(header.size()));
  out.write(reinterpret_cast<const char*>(volume.data.data()),
            static_cast<std::streamsize>(volume.data.size() * sizeof(float)));
  if (!out) throw IoError(path.string() + ": write failed");
}

}  // namespace headforge::io::detail
