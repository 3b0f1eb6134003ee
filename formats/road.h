// Roads, sampled in position (docs/formats.md, "Road"). One loader, three formats, told apart by
// content:
//   1. CSV with header s,vlim,alt                [m, m/s, m]
//   2. the thesis Road_Matrix text (Appendix A): '%' comments, "Road_Matrix = [" then rows of
//      "row, pos, vlim, alt", closed by "];"
//   3. VECTO cycle .vdri: header <s>,<v>,<grad>,<stop> [m, km/h, %, s]; each row holds until the
//      next; altitude alt(s_{j+1}) = alt(s_j) + (s_{j+1} − s_j)·grad_j/100, alt(0) = 0; a row with
//      <stop> > 0 is a stop (its <v> is 0). Other VECTO columns are ignored.
// Validated: positions strictly increasing, vlim > 0 except at stops, every value finite, at least
// two points.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace longhaul {

enum class RoadFormat { kCsv, kRoadMatrix, kVdri };

struct Road {
  std::vector<double> s;     // position of each point [m], strictly increasing
  std::vector<double> vlim;  // speed limit from this point on [m/s]; 0 only at a stop
  std::vector<double> alt;   // altitude at this point [m]
  std::vector<double> stop;  // stop time at this point [s]; 0 where the road does not stop
  std::string source;        // where it came from, for messages
  RoadFormat format = RoadFormat::kCsv;

  std::size_t size() const { return s.size(); }
  double length() const { return s.empty() ? 0.0 : s.back() - s.front(); }
};

// Parses any of the three formats (told apart by content); `source` names it in errors.
Road ParseRoad(std::string_view text, const std::string& source);
Road ReadRoad(const std::filesystem::path& path);

// Writes the road in the CSV format (s,vlim,alt; a stop column `stop` is added when the road has
// a stop); written beside and renamed.
void WriteRoadCsv(const std::filesystem::path& path, const Road& road);
// The text WriteRoadCsv writes; ParseRoad reads it back to the same values.
std::string FormatRoadCsv(const Road& road);

}  // namespace longhaul
