// Label lookup tables (issue 20): the colours and names of a label map's labels, as mricron
// ships them beside its atlases (aal.nii.gz with aal.nii.lut and aal.nii.txt): a colour table
// of 256 entries (label l takes entry l mod 256) in ImageJ's format, and a text list of
// "index name [more]" lines. Read by openData for grids from files; shown by the renderers
// (label colours), picks and the page (names).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "math/types.h"

namespace rs {

struct LabelTable {
  std::vector<Vec3f> colors;              // 256 entries (0..1), or empty: the default colours
  std::map<int64_t, std::string> names;   // label id -> name
  std::string colorsSource, namesSource;  // the files they came from
};

// An ImageJ / mricron colour table: 768 bytes (256 reds, then greens, then blues), or text lines
// whose last three numbers are red, green, blue in 0..255 (with a fourth before them, the
// index; lines starting with '*' or '#' and lines of fewer numbers are headers). Throws
// rs::Error naming `what` and the problem.
std::vector<Vec3f> parseLutColors(const std::string& bytes, const std::string& what);
// "index name [more words]" per line (the name: the second word); blank lines and lines whose
// first word is not an integer are skipped. Throws rs::Error for a file over 16 MiB.
std::map<int64_t, std::string> parseLabelNames(const std::string& text, const std::string& what);

// A colour table or label list file's bytes; throws rs::Error naming it when it cannot be read
// or has more than 16 MiB.
std::string readTableFile(const std::string& path);

// The tables beside a grid file: for D.nii.gz (or D.nii, D.vti, ...) the first of
// D.nii.lut / D.lut for colours and D.nii.txt / D.txt for names. Null when there are none.
// A broken table throws rs::Error naming it (a label map with wrong colours or names is
// worse than none).
std::shared_ptr<const LabelTable> findLabelTable(const std::string& dataPath);

}  // namespace rs
