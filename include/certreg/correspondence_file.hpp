#pragma once

#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "certreg/correspondence.hpp"

namespace certreg {

/// The text format, one correspondence a line ('#' starts a comment; blank lines and CRLF are
/// fine), x the measured point, X a point of the primitive, d a direction, n a normal, w a weight:
///   point x y z X Y Z [w]
///   line  x y z X Y Z dx dy dz [w]
///   plane x y z X Y Z nx ny nz [w]
struct CorrespondenceFile {
  std::vector<Correspondence> correspondences;
  std::vector<int> line_numbers;  // 1-based source line of each correspondence
  std::optional<int> error_line;  // set when the text is malformed
  std::string error;              // the reason, without the location
};

CorrespondenceFile parseCorrespondences(std::istream& input);
/// Reads a file; a file that cannot be opened is reported with error_line 0.
CorrespondenceFile readCorrespondenceFile(const std::string& path);

/// Writes correspondences in the format above (17 significant digits, weights when not 1).
void writeCorrespondences(std::ostream& output, const std::vector<Correspondence>& correspondences);

}  // namespace certreg
