#pragma once
// `knitcal report`: figures (PNG, through gnuplot) and a markdown page for
// any knitcal result file.
//
//  * protocol runs: the measured curve, loading and unloading branches in
//    different colours and styles, with the three rib regimes (fitted line
//    pieces and break lines) when the file has /regimes; the KES figure table
//    in SI and KES units; release runs add strain against time with the
//    residual strains marked; relax runs the relaxed loop size;
//  * fit files: each target (points) against its fitted curve (line), the
//    parameter table with uncertainties, the correlation matrix (table and
//    heat map) and the cost per iteration;
//  * simulate files: energy per term against time;
//  * every file with a swatch model: the swatch at rest and at its largest
//    deformation (frame label "extreme", else the last frame), smoothed
//    yarn centrelines in an x–y view coloured by z, and a 3-D view.
//
// Nothing is left half-written: the input is checked first (format,
// frame), then everything is rendered into a staging folder. When DIR does
// not exist the staging folder is its sibling DIR.tmp-XXXXXX and is renamed
// to DIR at the end; when DIR exists (other files in it are left alone) the
// staging folder is DIR/.report.tmp-XXXXXX and its files are renamed into
// DIR one by one, report.md last. Any failure removes the staging folder.
#include <optional>
#include <string>
#include <vector>

#include "reports/result_file.hpp"

namespace knitcal {

struct ReportOptions {
  // The deformed frame to picture; default: label "extreme", else the last.
  std::optional<int> frame;
  bool swatch = true;            // the swatch pictures (rest and deformed)
  bool view_3d = true;           // add a 3-D view of each swatch picture
  int samples_per_segment = 6;   // Catmull–Rom samples per yarn segment
};

struct ReportSummary {
  std::string dir;                  // the report folder
  ResultKind kind = ResultKind::Swatch;
  std::vector<std::string> files;   // written, relative to dir (report.md last)
};

// Throws InputError (not a knitcal result, frame out of range, an output
// folder that cannot be created or written) or GnuplotError.
ReportSummary write_report(const std::string& h5_path, const std::string& out_dir,
                           const ReportOptions& options = {});

// A human label for a unit-named column: "force_N_per_m" → "force per
// width (N/m)", "strain" → "strain", unknown names unchanged.
std::string column_label(const std::string& column);

}  // namespace knitcal
