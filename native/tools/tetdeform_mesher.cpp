// tetdeform_mesher: TetGen in a process of its own, so that a crash, abort or endless loop inside
// TetGen ends this process and not the one that asked (Blender, with the user's unsaved work).
// addon/tetdeform/mesher.py spawns it with a time limit and turns a signal, a timeout or an exit
// without a reply into an error message.
//
// Request on stdin, reply on stdout, both little-endian binary (the Python side packs them):
//   request: "TDMESH1\n", int32 kind (0 tetrahedralize, 1 user cage), float64 quality,
//            max_volume, max_relative_volume, weld_tolerance, int32 preserve_surface,
//            int64 #V, #F, then #V*3 float64 and #F*3 int32 (row-major)
//   reply:   "TDMESH1\n", int32 status (0 ok, 1 invalid input, 2 TetGen failed), then
//            ok: int64 #V, #T, int32 num_surface_vertices, #V*3 float64, #T*4 int32;
//            error: int64 length and the message (the text the in-process call would throw).
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>

#include "tetdeform/cage.h"
#include "tetdeform/tetrahedralize.h"

using namespace tetdeform;

namespace {

constexpr char kMagic[8] = {'T', 'D', 'M', 'E', 'S', 'H', '1', '\n'};
// Larger requests are not surfaces anyone deforms; refusing them keeps a corrupt length from
// allocating all memory.
constexpr std::int64_t kMaxRows = std::int64_t(1) << 28;

enum Status : std::int32_t { kOk = 0, kInvalidInput = 1, kFailed = 2 };

void readExactly(void* data, size_t bytes) {
  if (bytes > 0 && std::fread(data, 1, bytes, stdin) != bytes)
    throw std::runtime_error("tetdeform_mesher: truncated request");
}

template <typename T>
T read() {
  T value;
  readExactly(&value, sizeof value);
  return value;
}

std::int64_t readRows() {
  const auto rows = read<std::int64_t>();
  if (rows < 0 || rows > kMaxRows) throw std::runtime_error("tetdeform_mesher: bad array length");
  return rows;
}

template <typename T>
void write(const T& value) {
  std::fwrite(&value, sizeof value, 1, stdout);
}

void writeError(Status status, const std::string& message) {
  std::fwrite(kMagic, 1, sizeof kMagic, stdout);
  write<std::int32_t>(status);
  write<std::int64_t>(static_cast<std::int64_t>(message.size()));
  std::fwrite(message.data(), 1, message.size(), stdout);
}

void writeResult(const TetrahedralizeResult& r) {
  std::fwrite(kMagic, 1, sizeof kMagic, stdout);
  write<std::int32_t>(kOk);
  write<std::int64_t>(r.vertices.rows());
  write<std::int64_t>(r.tets.rows());
  write<std::int32_t>(r.num_surface_vertices);
  std::fwrite(r.vertices.data(), sizeof(double), r.vertices.size(), stdout);
  std::fwrite(r.tets.data(), sizeof(int), r.tets.size(), stdout);
}

TetrahedralizeResult mesh() {
  char magic[sizeof kMagic];
  readExactly(magic, sizeof magic);
  if (std::memcmp(magic, kMagic, sizeof kMagic) != 0)
    throw std::runtime_error("tetdeform_mesher: not a request of this version");
  const auto kind = read<std::int32_t>();
  TetrahedralizeOptions o;
  o.quality = read<double>();
  o.max_volume = read<double>();
  o.max_relative_volume = read<double>();
  o.weld_tolerance = read<double>();
  o.preserve_surface = read<std::int32_t>() != 0;
  const std::int64_t nv = readRows(), nf = readRows();
  Points V(nv, 3);
  Triangles F(nf, 3);
  readExactly(V.data(), sizeof(double) * V.size());
  readExactly(F.data(), sizeof(int) * F.size());
  return kind == 1 ? userCage(V, F, o) : tetrahedralize(V, F, o);
}

}  // namespace

int main() {
  try {
    writeResult(mesh());
  } catch (const std::invalid_argument& e) {
    writeError(kInvalidInput, e.what());
  } catch (const std::exception& e) {
    writeError(kFailed, e.what());
  }
  return std::fflush(stdout) == 0 ? 0 : 1;
}
