#pragma once
// `knitcal export`: one state of a result file as VTK XML PolyData (.vtp,
// ASCII), for ParaView and friends. One polyline (cell) per yarn pass
// through that pass's raw contact nodes, in yarn order; a node on two passes
// appears once per pass (its arc coordinate differs). Point data:
//   radius        yarn radius, m
//   arc_s         the node's arc coordinate on that pass, m
//   node          the contact node index
//   displacement  x − x_rest (3 components), m; x_rest = /state/x
// Cell data: pass (the pass index = course). Field data: TimeValue (s) when
// the frame has a time. Written to PATH.tmp-PID and renamed into place.
#include <string>

namespace knitcal {

// Frame index meaning "the last frame".
constexpr int kLastFrame = -1;

struct VtpSummary {
  std::string path;
  int frame = 0, frames = 0;
  long long points = 0, lines = 0;
};

// Throws InputError: not a knitcal result, no swatch model, a frame out of
// range ("frame K out of range (N frames, 0..N-1)"), an output that cannot
// be written.
VtpSummary export_vtp(const std::string& h5_path, int frame, const std::string& out_path);

// "last" → kLastFrame, "12" → 12; anything else → InputError naming `source`.
int parse_frame(const std::string& text, const std::string& source);

}  // namespace knitcal
