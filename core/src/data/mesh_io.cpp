#include "essgraph/data/mesh_io.h"

#include <fnmatch.h>

#include <OpenMesh/Core/IO/MeshIO.hh>  // must precede the kernel headers
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <mutex>
#include <sstream>

#include "essgraph/util/file_util.h"
#include "util/text_number.h"

namespace essgraph {
namespace {

namespace fs = std::filesystem;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

/// Cursor over one line of text.
struct LineParser {
  const char* p;
  const char* end;
  void skip_space() {
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
  }
  bool at_end() {
    skip_space();
    return p >= end;
  }
  bool number(double& out) { return scan(out); }
  bool integer(long long& out) { return scan(out); }
  template <class T>
  bool scan(T& out) {
    skip_space();
    const char* const next = text_number::ScanNumber(p, end, out);
    if (!next) return false;
    p = next;
    return true;
  }
};

Status ObjError(const fs::path& path, std::size_t line, const std::string& what) {
  return InvalidArgumentError(path.string() + ":" + std::to_string(line) + ": " + what);
}

StatusOr<MeshFile> ReadObj(const fs::path& path) {
  ESSGRAPH_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  std::vector<float> xyz;
  xyz.reserve(text.size() / 16);
  MeshFile mesh;
  std::vector<std::pair<std::size_t, std::vector<long long>>> raw_faces;  // line, indices as written
  const char* p = text.data();
  const char* const end = p + text.size();
  std::size_t line = 0;
  while (p < end) {
    ++line;
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', end - p));
    if (!eol) eol = end;
    LineParser lp{p, eol};
    lp.skip_space();
    if (lp.p + 1 < eol && lp.p[0] == 'v' && (lp.p[1] == ' ' || lp.p[1] == '\t')) {
      lp.p += 2;
      double c[3];
      for (double& v : c)
        if (!lp.number(v)) return ObjError(path, line, "expected 3 coordinates after 'v'");
      for (double v : c)
        if (!std::isfinite(v)) return ObjError(path, line, "non-finite vertex coordinate");
      xyz.insert(xyz.end(), {float(c[0]), float(c[1]), float(c[2])});
    } else if (lp.p + 1 < eol && lp.p[0] == 'f' && (lp.p[1] == ' ' || lp.p[1] == '\t')) {
      lp.p += 2;
      std::vector<long long> idx;
      while (!lp.at_end()) {
        long long v;
        if (!lp.integer(v)) return ObjError(path, line, "malformed face index");
        idx.push_back(v);
        while (lp.p < eol && *lp.p != ' ' && *lp.p != '\t' && *lp.p != '\r') ++lp.p;  // skip /vt/vn
      }
      if (idx.size() < 3) return ObjError(path, line, "face with " + std::to_string(idx.size()) + " vertices");
      raw_faces.emplace_back(line, std::move(idx));
    }
    p = eol + 1;
  }
  const std::size_t nv = xyz.size() / 3;
  if (nv == 0) return InvalidArgumentError(path.string() + ": no vertices (empty or truncated file)");
  mesh.faces.reserve(raw_faces.size());
  for (auto& [fline, idx] : raw_faces) {
    std::vector<std::uint32_t> face(idx.size());
    for (std::size_t k = 0; k < idx.size(); ++k) {
      // OBJ indices are 1-based; negative ones count back from the last vertex read so far. We resolve
      // negative ones against the total count, which is what files with trailing faces mean.
      const long long v = idx[k] > 0 ? idx[k] - 1 : static_cast<long long>(nv) + idx[k];
      if (idx[k] == 0 || v < 0 || v >= static_cast<long long>(nv))
        return ObjError(
            path, fline,
            "face index " + std::to_string(idx[k]) + " out of range (file has " + std::to_string(nv) + " vertices)");
      face[k] = static_cast<std::uint32_t>(v);
    }
    mesh.faces.push_back(std::move(face));
  }
  if (mesh.faces.empty()) return InvalidArgumentError(path.string() + ": no faces (truncated file?)");
  mesh.positions = Eigen::Map<FramePositions>(xyz.data(), static_cast<Eigen::Index>(nv), 3);
  return mesh;
}

StatusOr<MeshFile> ReadOff(const fs::path& path) {
  ESSGRAPH_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  std::istringstream in(text);
  std::string header;
  std::size_t line = 0;
  auto next_line = [&](std::string& out) {
    while (std::getline(in, out)) {
      ++line;
      const auto hash = out.find('#');
      if (hash != std::string::npos) out.resize(hash);
      if (out.find_first_not_of(" \t\r") != std::string::npos) return true;
    }
    return false;
  };
  if (!next_line(header) || header.rfind("OFF", 0) != 0) return ObjError(path, line, "expected an 'OFF' header");
  std::string rest = header.substr(3);
  if (rest.find_first_not_of(" \t\r") == std::string::npos && !next_line(rest))
    return ObjError(path, line, "missing vertex/face counts");
  std::istringstream counts(rest);
  long long nv = -1, nf = -1;
  counts >> nv >> nf;
  if (!counts || nv <= 0 || nf <= 0) return ObjError(path, line, "bad vertex/face counts");
  MeshFile mesh;
  mesh.positions.resize(nv, 3);
  std::string l;
  for (long long v = 0; v < nv; ++v) {
    if (!next_line(l)) return ObjError(path, line, "truncated: expected " + std::to_string(nv) + " vertices");
    LineParser lp{l.data(), l.data() + l.size()};
    for (int k = 0; k < 3; ++k) {
      double c;
      if (!lp.number(c)) return ObjError(path, line, "expected 3 coordinates");
      if (!std::isfinite(c)) return ObjError(path, line, "non-finite vertex coordinate");
      mesh.positions(v, k) = static_cast<float>(c);
    }
  }
  for (long long f = 0; f < nf; ++f) {
    if (!next_line(l)) return ObjError(path, line, "truncated: expected " + std::to_string(nf) + " faces");
    LineParser lp{l.data(), l.data() + l.size()};
    long long n;
    if (!lp.integer(n) || n < 3) return ObjError(path, line, "bad face vertex count");
    std::vector<std::uint32_t> face(n);
    for (long long k = 0; k < n; ++k) {
      long long v;
      if (!lp.integer(v)) return ObjError(path, line, "expected " + std::to_string(n) + " face indices");
      if (v < 0 || v >= nv)
        return ObjError(
            path, line,
            "face index " + std::to_string(v) + " out of range (file has " + std::to_string(nv) + " vertices)");
      face[k] = static_cast<std::uint32_t>(v);
    }
    mesh.faces.push_back(std::move(face));
  }
  return mesh;
}

/// OpenMesh reports problems on its own streams; capture them during a read so that they become errors.
std::mutex g_openmesh_mutex;

StatusOr<MeshFile> ReadWithOpenMesh(const fs::path& path) {
  using Mesh = OpenMesh::PolyMesh_ArrayKernelT<>;
  std::lock_guard<std::mutex> lock(g_openmesh_mutex);
  std::ostringstream errors;
  omerr().disconnect(std::cerr);
  omerr().connect(errors);
  omlog().disable();
  Mesh m;
  OpenMesh::IO::Options opt;
  const bool ok = OpenMesh::IO::read_mesh(m, path.string(), opt);
  omerr().flush();
  omerr().disconnect(errors);
  omerr().connect(std::cerr);
  if (!ok)
    return InvalidArgumentError(path.string() + ": OpenMesh could not read the file" +
                                (errors.str().empty() ? "" : ": " + errors.str()));
  if (!errors.str().empty()) return InvalidArgumentError(path.string() + ": " + errors.str());
  if (m.n_vertices() == 0) return InvalidArgumentError(path.string() + ": no vertices");
  MeshFile mesh;
  mesh.positions.resize(static_cast<Eigen::Index>(m.n_vertices()), 3);
  for (auto v : m.vertices()) {
    const auto p = m.point(v);
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(p[k]))
        return InvalidArgumentError(path.string() + ": vertex " + std::to_string(v.idx()) +
                                    " has a non-finite coordinate");
      mesh.positions(v.idx(), k) = p[k];
    }
  }
  for (auto f : m.faces()) {
    std::vector<std::uint32_t> face;
    for (auto v : m.fv_range(f)) face.push_back(static_cast<std::uint32_t>(v.idx()));
    mesh.faces.push_back(std::move(face));
  }
  return mesh;
}

std::string FaceText(const std::vector<std::uint32_t>& f) {
  std::string s = "(";
  for (std::size_t i = 0; i < f.size(); ++i) s += (i ? " " : "") + std::to_string(f[i]);
  return s + ")";
}

}  // namespace

StatusOr<MeshFile> ReadMeshFile(const fs::path& path) {
  if (!fs::exists(path)) return NotFoundError("no such file: " + path.string());
  const std::string ext = Lower(path.extension().string());
  if (ext == ".obj") return ReadObj(path);
  if (ext == ".off") return ReadOff(path);
  if (ext == ".ply") return ReadWithOpenMesh(path);
  return InvalidArgumentError(path.string() + ": unsupported mesh format '" + ext + "' (expected .obj, .ply or .off)");
}

Topology TriangulateFaces(const std::vector<std::vector<std::uint32_t>>& faces, std::uint32_t num_vertices) {
  Topology t;
  t.num_vertices = num_vertices;
  for (const auto& f : faces)
    for (std::size_t k = 1; k + 1 < f.size(); ++k) t.triangles.push_back({f[0], f[k], f[k + 1]});
  return t;
}

StatusOr<MeshFormat> ParseMeshFormat(const std::string& name) {
  const std::string n = Lower(name);
  if (n == "obj") return MeshFormat::kObj;
  if (n == "ply") return MeshFormat::kPly;
  return InvalidArgumentError("unknown format '" + name + "' (expected obj or ply)");
}

const char* MeshFormatExtension(MeshFormat f) { return f == MeshFormat::kObj ? ".obj" : ".ply"; }

namespace {

void AppendUint(std::string& out, std::uint32_t v) {
  char buf[16];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace

MeshWriter::MeshWriter(const Topology& topo, MeshFormat format)
    : format_(format), num_faces_(static_cast<std::uint32_t>(topo.triangles.size())) {
  if (format == MeshFormat::kObj) {
    faces_.reserve(topo.triangles.size() * 24);
    for (const Triangle& t : topo.triangles) {
      faces_ += "f ";
      AppendUint(faces_, t[0] + 1);
      faces_ += ' ';
      AppendUint(faces_, t[1] + 1);
      faces_ += ' ';
      AppendUint(faces_, t[2] + 1);
      faces_ += '\n';
    }
  } else {
    faces_.resize(topo.triangles.size() * 13);
    char* w = faces_.data();
    for (const Triangle& t : topo.triangles) {
      *w++ = 3;
      for (std::uint32_t i : t) {
        const std::int32_t s = static_cast<std::int32_t>(i);
        std::memcpy(w, &s, 4);
        w += 4;
      }
    }
  }
}

Status MeshWriter::Write(const fs::path& path, const FrameView& pos, Sync sync) const {
  std::string out;
  if (format_ == MeshFormat::kObj) {
    out.resize(pos.rows() * (1 + 3 * (1 + 18) + 1) + faces_.size());  // "v", 3 x (" " + number), "\n"
    char* w = out.data();
    for (Eigen::Index v = 0; v < pos.rows(); ++v) {
      *w++ = 'v';
      for (int k = 0; k < 3; ++k) {
        *w++ = ' ';
        // Shortest round-trip float: at most 15 characters ("-1.23456789e-10" style); 18 reserved.
        w = std::to_chars(w, w + 18, pos(v, k)).ptr;
      }
      *w++ = '\n';
    }
    std::memcpy(w, faces_.data(), faces_.size());
    out.resize(static_cast<std::size_t>(w - out.data()) + faces_.size());
  } else {
    out = "ply\nformat binary_little_endian 1.0\ncomment essgraph\nelement vertex " + std::to_string(pos.rows()) +
          "\nproperty float x\nproperty float y\nproperty float z\nelement face " + std::to_string(num_faces_) +
          "\nproperty list uchar int vertex_indices\nend_header\n";
    const std::size_t header = out.size();
    out.resize(header + pos.rows() * 12 + faces_.size());
    char* w = out.data() + header;
    for (Eigen::Index v = 0; v < pos.rows(); ++v)
      for (int k = 0; k < 3; ++k) {
        const float c = pos(v, k);
        std::memcpy(w, &c, 4);
        w += 4;
      }
    std::memcpy(w, faces_.data(), faces_.size());
  }
  return AtomicWriteFile(path, out, sync);
}

Status WriteMeshFile(const fs::path& path, const Topology& topo, const FrameView& pos, MeshFormat format) {
  return MeshWriter(topo, format).Write(path, pos, Sync::kYes);
}

bool NaturalLess(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      std::size_t i2 = i, j2 = j;
      while (i2 < a.size() && a[i2] == '0') ++i2;
      while (j2 < b.size() && b[j2] == '0') ++j2;
      std::size_t ie = i2, je = j2;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      if (ie - i2 != je - j2) return ie - i2 < je - j2;
      const int c = a.compare(i2, ie - i2, b, j2, je - j2);
      if (c != 0) return c < 0;
      if ((i2 - i) != (j2 - j)) return (i2 - i) < (j2 - j);  // fewer leading zeros first
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

StatusOr<std::vector<fs::path>> ListFrameFiles(const fs::path& folder_or_glob) {
  fs::path dir = folder_or_glob;
  std::string pattern;
  const std::string name = folder_or_glob.filename().string();
  if (name.find_first_of("*?[") != std::string::npos) {
    dir = folder_or_glob.parent_path();
    pattern = name;
  }
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return NotFoundError("no such folder: " + dir.string());
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file()) continue;
    const std::string fname = e.path().filename().string();
    if (!pattern.empty()) {
      if (fnmatch(pattern.c_str(), fname.c_str(), 0) != 0) continue;
    } else {
      const std::string ext = Lower(e.path().extension().string());
      if (ext != ".obj" && ext != ".ply" && ext != ".off") continue;
    }
    files.push_back(e.path());
  }
  if (ec) return InvalidArgumentError("cannot list " + dir.string() + ": " + ec.message());
  if (files.empty()) return InvalidArgumentError("no frame files (.obj, .ply, .off) in " + folder_or_glob.string());
  std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
    return NaturalLess(a.filename().string(), b.filename().string());
  });
  return files;
}

StatusOr<Clip> LoadFrameFiles(const std::vector<fs::path>& files, const FrameFolderOptions& opt,
                              ConnectivityReference& ref) {
  if (files.empty()) return InvalidArgumentError("clip '" + opt.clip_name + "' has no frame files");
  if (!(opt.fps > 0) || !std::isfinite(opt.fps))
    return InvalidArgumentError("clip '" + opt.clip_name + "': frame rate must be positive");
  Clip clip;
  clip.name = opt.clip_name;
  clip.fps = opt.fps;
  clip.labels = opt.labels;
  clip.cyclic = opt.cyclic;
  for (const fs::path& file : files) {
    ESSGRAPH_ASSIGN_OR_RETURN(MeshFile mesh, ReadMeshFile(file));
    const auto nv = static_cast<std::uint32_t>(mesh.positions.rows());
    if (ref.empty()) {
      ref.file = file;
      ref.topology = TriangulateFaces(mesh.faces, nv);
      ref.faces = std::move(mesh.faces);
    } else {
      if (nv != ref.topology.num_vertices)
        return InvalidArgumentError(file.string() + ": " + std::to_string(nv) + " vertices, but " + ref.file.string() +
                                    " has " + std::to_string(ref.topology.num_vertices) +
                                    " (one topology per dataset)");
      const std::size_t n = std::min(mesh.faces.size(), ref.faces.size());
      for (std::size_t f = 0; f < n; ++f)
        if (mesh.faces[f] != ref.faces[f])
          return InvalidArgumentError(file.string() + ": face " + std::to_string(f) + " is " + FaceText(mesh.faces[f]) +
                                      " but in " + ref.file.string() + " it is " + FaceText(ref.faces[f]) +
                                      " (connectivity must be identical in every frame)");
      if (mesh.faces.size() != ref.faces.size())
        return InvalidArgumentError(file.string() + ": " + std::to_string(mesh.faces.size()) + " faces, but " +
                                    ref.file.string() + " has " + std::to_string(ref.faces.size()) +
                                    " (first differing face: " + std::to_string(n) + ")");
    }
    if (clip.num_vertices == 0) {
      clip.num_vertices = nv;
      clip.positions.reserve(std::size_t(nv) * 3 * files.size());
    }
    clip.append_frame(mesh.positions);
  }
  return clip;
}

}  // namespace essgraph
