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
  std::vector<int> line_numbers;  ///< 1-based source line of each correspondence
  std::optional<int> error_line;  ///< set when the text is malformed
  std::string error;              ///< the reason, without the location; empty when read whole

  bool ok() const { return error.empty(); }
};

CorrespondenceFile parseCorrespondences(std::istream& input);
/// Reads a file; one that cannot be opened or is a directory gets an error without a line.
CorrespondenceFile readCorrespondenceFile(const std::string& path);
/// "PATH:LINE: reason" for a malformed text, "PATH: reason" for a file that could not be read.
std::string describeError(const std::string& path, const CorrespondenceFile& file);

/// Writes correspondences in the format above (17 significant digits, weights when not 1).
void writeCorrespondences(std::ostream& output, const std::vector<Correspondence>& correspondences);

}  // namespace certreg
