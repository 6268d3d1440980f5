#include "render.h"

#include <zlib.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include "essgraph/util/file_util.h"

namespace essgraph {
namespace {

void PutBE32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<std::uint8_t>(v >> s));
}

void PutChunk(std::vector<std::uint8_t>& out, const char* type, const std::vector<std::uint8_t>& data) {
  PutBE32(out, static_cast<std::uint32_t>(data.size()));
  const std::size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), data.begin(), data.end());
  const uLong crc = crc32(0L, out.data() + start, static_cast<uInt>(out.size() - start));
  PutBE32(out, static_cast<std::uint32_t>(crc));
}

const std::array<std::array<std::uint8_t, 3>, 10> kPalette = {{{31, 119, 180},
                                                               {255, 127, 14},
                                                               {44, 160, 44},
                                                               {214, 39, 40},
                                                               {148, 103, 189},
                                                               {140, 86, 75},
                                                               {227, 119, 194},
                                                               {127, 127, 127},
                                                               {188, 189, 34},
                                                               {23, 190, 207}}};

std::string Hex(const std::array<std::uint8_t, 3>& c) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c[0], c[1], c[2]);
  return buf;
}

}  // namespace

std::vector<std::uint8_t> EncodePng(const Image& img) {
  std::vector<std::uint8_t> raw;
  raw.reserve(std::size_t(img.height) * (img.width * 3 + 1));
  for (int y = 0; y < img.height; ++y) {
    raw.push_back(0);  // filter: none
    const auto* row = img.rgb.data() + std::size_t(y) * img.width * 3;
    raw.insert(raw.end(), row, row + img.width * 3);
  }
  uLongf zlen = compressBound(static_cast<uLong>(raw.size()));
  std::vector<std::uint8_t> z(zlen);
  compress2(z.data(), &zlen, raw.data(), static_cast<uLong>(raw.size()), 6);
  z.resize(zlen);
  std::vector<std::uint8_t> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::vector<std::uint8_t> ihdr;
  PutBE32(ihdr, static_cast<std::uint32_t>(img.width));
  PutBE32(ihdr, static_cast<std::uint32_t>(img.height));
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});  // 8-bit, RGB, deflate, adaptive filter, no interlace
  PutChunk(out, "IHDR", ihdr);
  PutChunk(out, "IDAT", z);
  PutChunk(out, "IEND", {});
  return out;
}

Status WritePng(const std::filesystem::path& path, const Image& img) { return AtomicWriteFile(path, EncodePng(img)); }

Image RenderFilmstrip(const Topology& topo, const Clip& clip, const FilmstripOptions& opt) {
  const int n = std::max(1, std::min<int>(opt.frames, static_cast<int>(clip.num_frames)));
  Image img(n * opt.tile_width, opt.tile_height, 250);
  if (clip.num_frames == 0) return img;
  const double az = opt.azimuth_deg * M_PI / 180, el = opt.elevation_deg * M_PI / 180;
  // Camera basis: right, up, and toward-the-viewer, from azimuth about +Y and elevation.
  const Eigen::Vector3d toward(std::sin(az) * std::cos(el), std::sin(el), std::cos(az) * std::cos(el));
  const Eigen::Vector3d right = Eigen::Vector3d::UnitY().cross(toward).normalized();
  const Eigen::Vector3d up = toward.cross(right);
  const Eigen::Vector3d light = (toward + 0.5 * up + 0.3 * right).normalized();

  std::vector<std::uint32_t> picks(n);
  for (int i = 0; i < n; ++i)
    picks[i] = n == 1 ? 0 : static_cast<std::uint32_t>(std::llround(double(i) * (clip.num_frames - 1) / (n - 1)));

  // One scale for all tiles: the largest projected extent of the sampled frames.
  double extent = 1e-9;
  std::vector<Eigen::Vector3d> centres(n);
  for (int i = 0; i < n; ++i) {
    const FrameView f = clip.frame(picks[i]);
    const Eigen::Vector3d c = FrameCentroid(f);
    centres[i] = c;
    for (Eigen::Index v = 0; v < f.rows(); ++v) {
      const Eigen::Vector3d p = f.row(v).cast<double>().transpose() - c;
      extent = std::max({extent, std::abs(p.dot(right)) * opt.tile_height / opt.tile_width, std::abs(p.dot(up))});
    }
  }
  if (!opt.follow_root)
    for (int i = 1; i < n; ++i) centres[i] = centres[0];
  const double scale = 0.45 * opt.tile_height / extent;

  std::vector<float> zbuf(std::size_t(img.width) * img.height);
  std::fill(zbuf.begin(), zbuf.end(), -std::numeric_limits<float>::infinity());
  for (int i = 0; i < n; ++i) {
    const FrameView f = clip.frame(picks[i]);
    const double cx = (i + 0.5) * opt.tile_width, cy = 0.5 * opt.tile_height;
    // Floor line under the tile, at the frame's lowest point.
    const int floor_y = std::clamp(static_cast<int>(cy - (f.col(1).minCoeff() - centres[i].y()) * scale * up.y()), 0,
                                   opt.tile_height - 1);
    for (int x = i * opt.tile_width + 8; x < (i + 1) * opt.tile_width - 8; ++x)
      for (int k = 0; k < 3; ++k) img.rgb[(std::size_t(floor_y) * img.width + x) * 3 + k] = 170;
    for (const Triangle& t : topo.triangles) {
      Eigen::Vector3d p[3], s[3];
      for (int k = 0; k < 3; ++k) {
        p[k] = f.row(t[k]).cast<double>().transpose();
        const Eigen::Vector3d q = p[k] - centres[i];
        s[k] = {cx + q.dot(right) * scale, cy - q.dot(up) * scale, q.dot(toward)};
      }
      Eigen::Vector3d nrm = (p[1] - p[0]).cross(p[2] - p[0]);
      if (nrm.norm() == 0) continue;
      nrm.normalize();
      const double facing = nrm.dot(toward);
      const double shade = 0.25 + 0.75 * std::max(0.0, nrm.dot(light) * (facing >= 0 ? 1 : -1));
      const std::array<double, 3> base = {0.55, 0.68, 0.86};
      const int x0 = std::max<int>(i * opt.tile_width, std::floor(std::min({s[0].x(), s[1].x(), s[2].x()})));
      const int x1 = std::min<int>((i + 1) * opt.tile_width - 1, std::ceil(std::max({s[0].x(), s[1].x(), s[2].x()})));
      const int y0 = std::max<int>(0, std::floor(std::min({s[0].y(), s[1].y(), s[2].y()})));
      const int y1 = std::min<int>(opt.tile_height - 1, std::ceil(std::max({s[0].y(), s[1].y(), s[2].y()})));
      const double area = (s[1].x() - s[0].x()) * (s[2].y() - s[0].y()) - (s[2].x() - s[0].x()) * (s[1].y() - s[0].y());
      if (std::abs(area) < 1e-12) continue;
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          const double px = x + 0.5, py = y + 0.5;
          const double w0 = ((s[1].x() - px) * (s[2].y() - py) - (s[2].x() - px) * (s[1].y() - py)) / area;
          const double w1 = ((s[2].x() - px) * (s[0].y() - py) - (s[0].x() - px) * (s[2].y() - py)) / area;
          const double w2 = 1 - w0 - w1;
          if (w0 < 0 || w1 < 0 || w2 < 0) continue;
          const float z = static_cast<float>(w0 * s[0].z() + w1 * s[1].z() + w2 * s[2].z());
          float& zb = zbuf[std::size_t(y) * img.width + x];
          if (z <= zb) continue;
          zb = z;
          for (int k = 0; k < 3; ++k)
            img.rgb[(std::size_t(y) * img.width + x) * 3 + k] =
                static_cast<std::uint8_t>(std::clamp(255.0 * base[k] * shade, 0.0, 255.0));
        }
    }
  }
  return img;
}

std::string TrajectoriesSvg(const Dataset& ds) {
  std::vector<std::vector<Eigen::Vector2d>> tracks;
  Eigen::Vector2d lo(1e30, 1e30), hi(-1e30, -1e30);
  for (const Clip& c : ds.clips) {
    std::vector<Eigen::Vector2d> t;
    for (std::uint32_t f = 0; f < c.num_frames; ++f) {
      const Eigen::Vector3d p = FrameCentroid(c.frame(f));
      t.emplace_back(p.x(), p.z());
      lo = lo.cwiseMin(t.back());
      hi = hi.cwiseMax(t.back());
    }
    tracks.push_back(std::move(t));
  }
  lo -= Eigen::Vector2d::Constant(0.5);
  hi += Eigen::Vector2d::Constant(0.5);
  const double span = std::max(hi.x() - lo.x(), hi.y() - lo.y());
  const double px = 600.0 / span;
  const int w = static_cast<int>((hi.x() - lo.x()) * px) + 220, h = static_cast<int>((hi.y() - lo.y()) * px) + 60;
  auto X = [&](double x) { return 20 + (x - lo.x()) * px; };
  auto Y = [&](double z) { return 40 + (z - lo.y()) * px; };
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << w << "\" height=\"" << h << "\" viewBox=\"0 0 " << w
    << ' ' << h
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s << "<text x=\"20\" y=\"20\" font-size=\"14\">" << ds.name
    << ": root trajectories seen from above (x right, z down; grid 1 m)</text>\n";
  for (double g = std::ceil(lo.x()); g <= hi.x(); g += 1)
    s << "<line x1=\"" << X(g) << "\" y1=\"" << Y(lo.y()) << "\" x2=\"" << X(g) << "\" y2=\"" << Y(hi.y())
      << "\" stroke=\"#e6e6e6\"/>\n";
  for (double g = std::ceil(lo.y()); g <= hi.y(); g += 1)
    s << "<line x1=\"" << X(lo.x()) << "\" y1=\"" << Y(g) << "\" x2=\"" << X(hi.x()) << "\" y2=\"" << Y(g)
      << "\" stroke=\"#e6e6e6\"/>\n";
  for (std::size_t c = 0; c < tracks.size(); ++c) {
    const std::string col = Hex(kPalette[c % kPalette.size()]);
    const auto& t = tracks[c];
    s << "<polyline fill=\"none\" stroke=\"" << col << "\" stroke-width=\"2\" points=\"";
    for (const auto& p : t) s << X(p.x()) << ',' << Y(p.y()) << ' ';
    s << "\"/>\n<circle cx=\"" << X(t.front().x()) << "\" cy=\"" << Y(t.front().y()) << "\" r=\"4\" fill=\"" << col
      << "\"/>\n";
    if (t.size() >= 2) {
      Eigen::Vector2d d = t.back() - t[t.size() - 2];
      for (std::size_t k = t.size() - 2; d.norm() < 1e-6 && k > 0; --k) d = t.back() - t[k - 1];
      if (d.norm() > 1e-9) {
        d.normalize();
        const Eigen::Vector2d e(X(t.back().x()), Y(t.back().y())), n(-d.y(), d.x());
        const Eigen::Vector2d a = e - 10 * d + 5 * n, b = e - 10 * d - 5 * n;
        s << "<polygon fill=\"" << col << "\" points=\"" << e.x() << ',' << e.y() << ' ' << a.x() << ',' << a.y() << ' '
          << b.x() << ',' << b.y() << "\"/>\n";
      }
    }
    const Clip& clip = ds.clips[c];
    std::string labels;
    for (const auto& l : clip.labels) labels += (labels.empty() ? "" : ",") + l;
    s << "<rect x=\"" << w - 190 << "\" y=\"" << 40 + 18 * c << "\" width=\"12\" height=\"12\" fill=\"" << col << "\"/>"
      << "<text x=\"" << w - 172 << "\" y=\"" << 50 + 18 * c << "\">" << clip.name << " [" << labels << "] "
      << clip.num_frames << " fr</text>\n";
  }
  s << "</svg>\n";
  return s.str();
}

}  // namespace essgraph
