// Pictures a person would rather look at than read: frames of a clip rendered to PNG (a small software
// rasteriser, flat-shaded, z-buffered), and root trajectories seen from above as SVG.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "essgraph/base/status.h"
#include "essgraph/data/dataset.h"

namespace essgraph {

/// RGB8 image, row-major, top row first.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  ///< width * height * 3
  Image(int w, int h, std::uint8_t grey = 255) : width(w), height(h), rgb(std::size_t(w) * h * 3, grey) {}
};

/// PNG bytes (8-bit RGB, zlib-compressed, no interlace).
std::vector<std::uint8_t> EncodePng(const Image& img);
Status WritePng(const std::filesystem::path& path, const Image& img);

struct FilmstripOptions {
  int frames = 6;        ///< frames sampled evenly over the clip
  int tile_width = 240;  ///< pixels per frame
  int tile_height = 360;
  double azimuth_deg = 30.0;  ///< camera turned about +Y from the +Z (front) view
  double elevation_deg = 12.0;
  bool follow_root = true;  ///< centre each frame on its own centroid (else one shared camera)
};

/// Renders `clip` as a row of frames, each one shaded with a light from the camera side. Every tile
/// shares one scale so sizes compare across frames.
Image RenderFilmstrip(const Topology& topo, const Clip& clip, const FilmstripOptions& opt = {});

/// SVG of the root trajectory (centroid projected on the floor, x right, z down the page) of every clip,
/// coloured per clip, with a start dot, an arrow at the end, a metre grid and a legend.
std::string TrajectoriesSvg(const Dataset& ds);

}  // namespace essgraph
