#include "essgraph/data/mesh_io.h"

#include <fnmatch.h>

#include <OpenMesh/Core/IO/MeshIO.hh>  // must precede the kernel headers
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <sstream>

#include "essgraph/util/file_util.h"
#include "util/text_guard.h"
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

/// The three coordinates as floats, or an error if one is not finite as a float (1e39 is finite as a
/// double, infinite as a float).
Status NarrowCoordinates(const double (&c)[3], float (&out)[3], const fs::path& path, std::size_t line) {
  for (int k = 0; k < 3; ++k) {
    out[k] = static_cast<float>(c[k]);
    if (!std::isfinite(out[k])) {
      char text[32];
      std::snprintf(text, sizeof text, "%g", c[k]);
      return ObjError(path, line, std::string("non-finite vertex coordinate ") + text + " (as a float)");
    }
  }
  return Status::Ok();
}

Status TooMany(const fs::path& path, std::size_t line, const char* what, std::uint64_t count, std::uint64_t limit) {
  return ObjError(path, line,
                  std::to_string(count) + " " + what + " exceed the limit of " + std::to_string(limit) + " per file");
}

StatusOr<MeshFile> ReadObj(const fs::path& path) {
  ESSGRAPH_ASSIGN_OR_RETURN(const std::string file_text, ReadFileText(path));
  const std::string_view text = text_guard::SkipUtf8Bom(file_text);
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
      float f[3];
      ESSGRAPH_RETURN_IF_ERROR(NarrowCoordinates(c, f, path, line));
      if (xyz.size() / 3 >= kMaxMeshVertices)
        return TooMany(path, line, "vertices", xyz.size() / 3 + 1, kMaxMeshVertices);
      xyz.insert(xyz.end(), {f[0], f[1], f[2]});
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
      if (raw_faces.size() >= kMaxMeshFaces) return TooMany(path, line, "faces", raw_faces.size() + 1, kMaxMeshFaces);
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
  ESSGRAPH_ASSIGN_OR_RETURN(const std::string file_text, ReadFileText(path));
  const std::string_view text = text_guard::SkipUtf8Bom(file_text);
  std::istringstream in{std::string(text)};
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
  if (nv > kMaxMeshVertices) return TooMany(path, line, "vertices", nv, kMaxMeshVertices);
  if (nf > kMaxMeshFaces) return TooMany(path, line, "faces", nf, kMaxMeshFaces);
  // One line per vertex ("x y z", at least 6 bytes with its newline) and per face ("3 a b c", 8): the
  // declared counts must fit in what is left of the file before anything is allocated for them.
  const auto rest_bytes = static_cast<long long>(text.size()) - std::max<long long>(0, in.tellg());
  if (6 * nv + 8 * nf - 1 > rest_bytes)
    return ObjError(path, line,
                    "truncated or wrong counts: declares " + std::to_string(nv) + " vertices and " +
                        std::to_string(nf) + " faces, more than the " + std::to_string(rest_bytes) +
                        " bytes after the header can hold");
  MeshFile mesh;
  mesh.positions.resize(nv, 3);
  std::string l;
  for (long long v = 0; v < nv; ++v) {
    if (!next_line(l)) return ObjError(path, line, "truncated: expected " + std::to_string(nv) + " vertices");
    LineParser lp{l.data(), l.data() + l.size()};
    double c[3];
    for (double& x : c)
      if (!lp.number(x)) return ObjError(path, line, "expected 3 coordinates");
    float f[3];
    ESSGRAPH_RETURN_IF_ERROR(NarrowCoordinates(c, f, path, line));
    for (int k = 0; k < 3; ++k) mesh.positions(v, k) = f[k];
  }
  for (long long f = 0; f < nf; ++f) {
    if (!next_line(l)) return ObjError(path, line, "truncated: expected " + std::to_string(nf) + " faces");
    LineParser lp{l.data(), l.data() + l.size()};
    long long n;
    if (!lp.integer(n) || n < 3) return ObjError(path, line, "bad face vertex count");
    if (n > static_cast<long long>(l.size() / 2))  // each index takes a digit and a space at least
      return ObjError(
          path, line,
          "face of " + std::to_string(n) + " vertices on a line of " + std::to_string(l.size()) + " characters");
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

/// Bytes of one value of a PLY scalar type, or 0 for a name that is not one.
int PlyTypeBytes(std::string_view t) {
  static constexpr std::pair<std::string_view, int> kTypes[] = {
      {"char", 1},  {"uchar", 1},   {"int8", 1},   {"uint8", 1},  {"short", 2}, {"ushort", 2},
      {"int16", 2}, {"uint16", 2},  {"int", 4},    {"uint", 4},   {"int32", 4}, {"uint32", 4},
      {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8}};
  for (const auto& [name, bytes] : kTypes)
    if (t == name) return bytes;
  return 0;
}

/// One element of a PLY header.
struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::uint64_t bytes = 0;  ///< least bytes of one element
  std::size_t line = 0;
  struct Property {
    bool list = false;            ///< a count, then that many values
    bool real = false;            ///< the (list's) values are float / double, else integers
    std::uint64_t max_count = 0;  ///< a list's count type's largest value
  };
  std::vector<Property> properties;
};

/// The body of an ASCII PLY file from byte `pos` on (line header_lines + 1), against its header.
Status CheckPlyAsciiBody(const fs::path& path, std::string_view text, std::size_t pos, std::size_t header_lines,
                         const std::vector<PlyElement>& elements) {
  std::size_t line = header_lines;
  auto fail = [&](const std::string& what) { return ObjError(path, line, what); };
  // ASCII: OpenMesh reads the body with stream extraction and sizes every list by its count, so a count the
  // file cannot back (0444444444444 after a short vertex line; "0-1" read as two integers, found by the
  // mesh_reader harness: 1 GB allocations) is refused here. Every value must be one whitespace-separated
  // word that is a number of its property's kind (so that stream extraction reads exactly that word), and
  // every list count a whole number within its type and no larger than the words left.
  std::vector<std::pair<std::string_view, std::size_t>> words;  // word, line
  {
    std::size_t at = pos, word_line = header_lines + 1;
    while (at < text.size()) {
      const char c = text[at];
      if (c == '\n') ++word_line;
      if (std::isspace(static_cast<unsigned char>(c))) {
        ++at;
        continue;
      }
      std::size_t e = at;
      while (e < text.size() && !std::isspace(static_cast<unsigned char>(text[e]))) ++e;
      words.emplace_back(text.substr(at, e - at), word_line);
      at = e;
    }
  }
  auto is_value = [](std::string_view word, bool real) {
    if (!real) return text_number::ParseNumber<std::int64_t>(word).has_value();
    // Digits, sign, point and exponent only: stream extraction reads neither "inf" nor "nan".
    return word.find_first_not_of("0123456789+-.eE") == std::string_view::npos &&
           text_number::ParseNumber<double>(word).has_value();
  };
  std::size_t w = 0;
  for (const PlyElement& e : elements)
    for (std::uint64_t k = 0; k < e.count; ++k)
      for (const PlyElement::Property& prop : e.properties) {
        const std::string where = " of element '" + text_guard::Printable(e.name) + "' " + std::to_string(k);
        if (w >= words.size()) {
          line = words.empty() ? header_lines : words.back().second;
          return fail("the PLY body ends inside element '" + text_guard::Printable(e.name) + "' " + std::to_string(k));
        }
        line = words[w].second;
        if (!prop.list) {
          if (!is_value(words[w].first, prop.real))
            return fail("PLY value '" + text_guard::Printable(words[w].first) + "'" + where + " is not " +
                        (prop.real ? "a number" : "an integer"));
          ++w;
          continue;
        }
        const auto n = text_number::ParseNumber<std::uint64_t>(words[w].first);
        if (!n || *n > prop.max_count || *n > words.size() - w - 1)
          return fail("PLY list count '" + text_guard::Printable(words[w].first) + "'" + where +
                      " is not a count the file holds (" + std::to_string(words.size() - w - 1) + " words left)");
        for (std::uint64_t i = 1; i <= *n; ++i)
          if (!is_value(words[w + i].first, prop.real)) {
            line = words[w + i].second;
            return fail("PLY list value '" + text_guard::Printable(words[w + i].first) + "'" + where + " is not " +
                        (prop.real ? "a number" : "an integer"));
          }
        w += 1 + *n;
      }
  return Status::Ok();
}

/// The PLY header checked before OpenMesh reads the file, because OpenMesh trusts it: a format line
/// without a version makes its reader loop forever, and it reserves memory for every declared element
/// count. Refused: control bytes in the header (only tab and CR besides printable text), no "ply" line, a format other
/// than ascii / binary_little_endian / binary_big_endian 1.0, unknown property types, elements above the limits, and
/// element counts that the bytes after the header cannot hold (a binary element takes the sum of its property sizes, a
/// list at least its count; an ASCII value at least one byte).
Status CheckPlyHeader(const fs::path& path) {
  ESSGRAPH_ASSIGN_OR_RETURN(const std::string file_text, ReadFileText(path));
  const std::string_view text = file_text;
  std::size_t pos = 0;
  std::size_t line = 0;
  bool ascii = false, have_format = false;
  std::uint64_t min_bytes = 0;
  std::vector<PlyElement> elements;
  auto fail = [&](const std::string& what) { return ObjError(path, line, what); };
  while (true) {
    if (pos >= text.size()) return fail("file ends inside the PLY header (no end_header)");
    const std::size_t eol = std::min(text.find('\n', pos), text.size());
    const std::string_view l = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line;
    // The header is text: OpenMesh splits its words at every isspace byte (a form feed too, which the
    // words below do not), and a NUL inside an element line made its reader loop forever.
    if (std::any_of(l.begin(), l.end(), [](char c) {
          const auto u = static_cast<unsigned char>(c);
          return (u < 0x20 && c != '\t' && c != '\r') || u == 0x7f;
        }))
      return fail("PLY header line '" + text_guard::Printable(l) + "' has a control byte (the header is text)");
    std::vector<std::string_view> tok;
    for (std::size_t i = 0; i < l.size();) {
      const std::size_t b = l.find_first_not_of(" \t\r", i);
      if (b == std::string_view::npos) break;
      const std::size_t e = std::min(l.find_first_of(" \t\r", b), l.size());
      tok.push_back(l.substr(b, e - b));
      i = e;
    }
    if (line == 1) {
      if (tok.size() != 1 || tok[0] != "ply") return fail("not a PLY file (the first line is not 'ply')");
      continue;
    }
    if (tok.empty() || tok[0] == "comment" || tok[0] == "obj_info") continue;
    if (tok[0] == "end_header") break;
    if (tok[0] == "format") {
      if (tok.size() != 3 || (tok[1] != "ascii" && tok[1] != "binary_little_endian" && tok[1] != "binary_big_endian") ||
          tok[2] != "1.0")
        return fail("expected 'format ascii|binary_little_endian|binary_big_endian 1.0', got '" +
                    text_guard::Printable(l) + "'");
      have_format = true;
      ascii = tok[1] == "ascii";
    } else if (tok[0] == "element") {
      const auto count = tok.size() == 3 ? text_number::ParseNumber<std::uint64_t>(tok[2]) : std::nullopt;
      if (!count) return fail("expected 'element NAME COUNT', got '" + text_guard::Printable(l) + "'");
      const bool is_vertex = tok[1] == "vertex";
      const std::uint64_t limit = is_vertex ? kMaxMeshVertices : kMaxMeshFaces;
      if (*count > limit) return TooMany(path, line, is_vertex ? "vertices" : "elements", *count, limit);
      elements.push_back({std::string(tok[1]), *count, 0, line, {}});
    } else if (tok[0] == "property") {
      if (elements.empty()) return fail("property before any element");
      const bool list = tok.size() == 5 && tok[1] == "list";
      if (!(list || tok.size() == 3) || !PlyTypeBytes(tok[1 + list]) || (list && !PlyTypeBytes(tok[3])))
        return fail("expected 'property TYPE NAME' or 'property list TYPE TYPE NAME' with PLY types, got '" +
                    text_guard::Printable(l) + "'");
      elements.back().bytes += ascii ? 1 : static_cast<std::uint64_t>(PlyTypeBytes(tok[1 + list]));
      const std::string_view value_type = tok[list ? 3 : 1];
      const bool real = value_type.substr(0, 5) == "float" || value_type.substr(0, 6) == "double";
      std::uint64_t max_count = 0;
      if (list) {
        const std::string_view ct = tok[2];
        if (ct.substr(0, 5) == "float" || ct.substr(0, 6) == "double")
          return fail("a PLY list count of type '" + text_guard::Printable(ct) + "' (counts are integers)");
        const int bytes = PlyTypeBytes(ct);
        max_count = bytes >= 4 ? 0x7fffffffu : (std::uint64_t(1) << (8 * bytes - (ct[0] == 'u' ? 0 : 1))) - 1;
      }
      elements.back().properties.push_back({list, real, max_count});
    } else {
      return fail("unknown PLY header line '" + text_guard::Printable(l) + "'");
    }
  }
  if (!have_format) return fail("no 'format' line in the PLY header");
  const std::size_t header_lines = line;
  const std::uint64_t body = pos >= text.size() ? 0 : text.size() - pos;
  for (const PlyElement& e : elements) {
    line = e.line;
    if (e.count > 0 && e.bytes == 0) return fail("element '" + text_guard::Printable(e.name) + "' has no properties");
    min_bytes += e.count * e.bytes;  // at most limit * 8 * properties: no overflow for header-sized input
    if (min_bytes > body)
      return fail(std::to_string(e.count) + " elements '" + text_guard::Printable(e.name) + "' do not fit in the " +
                  std::to_string(body) + " bytes after the header");
  }
  return ascii ? CheckPlyAsciiBody(path, text, pos, header_lines, elements) : Status::Ok();
}

/// OpenMesh reports problems on its own streams; capture them during a read so that they become errors.
std::mutex g_openmesh_mutex;

StatusOr<MeshFile> ReadWithOpenMesh(const fs::path& path) {
  using Mesh = OpenMesh::PolyMesh_ArrayKernelT<>;
  ESSGRAPH_RETURN_IF_ERROR(CheckPlyHeader(path));
  std::lock_guard<std::mutex> lock(g_openmesh_mutex);
  std::ostringstream errors;
  omerr().disconnect(std::cerr);
  omerr().connect(errors);
  omlog().disable();
  Mesh m;
  OpenMesh::IO::Options opt;
  bool ok = false;
  std::string thrown;
  try {
    ok = OpenMesh::IO::read_mesh(m, path.string(), opt);
  } catch (const std::exception& e) {  // bad_alloc and the like: nothing may escape core's API
    thrown = e.what();
  }
  omerr().flush();
  omerr().disconnect(errors);
  omerr().connect(std::cerr);
  const std::string said = text_guard::Printable(thrown.empty() ? errors.str() : thrown, 200);
  if (!ok)
    return InvalidArgumentError(path.string() + ": OpenMesh could not read the file" +
                                (said.empty() ? "" : ": " + said));
  if (!said.empty()) return InvalidArgumentError(path.string() + ": " + said);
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
