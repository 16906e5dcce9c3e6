#include "certreg/tools/correspondence_file.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <istream>
#include <ostream>
#include <sstream>
#include <string_view>

namespace certreg {

namespace {

// At most this many numbers a line are kept (a line or plane with its weight); more are counted.
constexpr std::size_t kMaxNumbers = 10;

bool parseWithStrtod(std::string_view word, double& value) {
  const std::string token(word);
  errno = 0;
  char* end = nullptr;
  value = std::strtod(token.c_str(), &end);
  // Out-of-range magnitudes (ERANGE) parse as +-inf or denormals; validation reports them.
  return end != token.c_str() && *end == '\0';
}

// std::from_chars (correctly rounded, as strtod, and several times faster) for the plain
// decimal numbers of files; strtod for whatever else it reads (a leading '+', hexadecimal,
// out-of-range magnitudes), so that the format accepts what it always did.
bool parseNumber(std::string_view word, double& value) {
  const char* end = word.data() + word.size();
  const std::from_chars_result fast = std::from_chars(word.data(), end, value);
  if (fast.ec == std::errc() && fast.ptr == end) return true;
  return parseWithStrtod(word, value);
}

// The whitespace that separates words, as for std::istream's >> in the C locale.
bool isSpace(char c) { return c == ' ' || (c >= '\t' && c <= '\r'); }

// The words of a line in turn, as views into it.
class Words {
 public:
  explicit Words(std::string_view line) : line_(line) {}
  // The next word into `word`; false at the end of the line.
  bool next(std::string_view& word) {
    while (at_ < line_.size() && isSpace(line_[at_])) ++at_;
    if (at_ == line_.size()) return false;
    const std::size_t start = at_;
    while (at_ < line_.size() && !isSpace(line_[at_])) ++at_;
    word = line_.substr(start, at_ - start);
    return true;
  }

 private:
  std::string_view line_;
  std::size_t at_ = 0;
};

// The correspondences of a whole text, line by line (as std::getline splits it).
CorrespondenceFile parseText(std::string_view text) {
  CorrespondenceFile file;
  std::string_view keyword, token;
  int line_number = 0;
  for (std::size_t start = 0; start < text.size();) {
    const std::size_t newline = std::min(text.find('\n', start), text.size());
    std::string_view line = text.substr(start, newline - start);
    start = newline + 1;
    ++line_number;
    Words words(line.substr(0, line.find('#')));
    if (!words.next(keyword)) continue;
    std::array<double, kMaxNumbers> numbers{};
    std::size_t count = 0;
    while (words.next(token)) {
      double value = 0.0;
      if (!parseNumber(token, value)) {
        file.error_line = line_number;
        file.error = "not a number: '" + std::string(token) + "'";
        return file;
      }
      if (count < kMaxNumbers) numbers[count] = value;
      ++count;
    }
    std::size_t required = 0;
    PrimitiveType type = PrimitiveType::kPoint;
    if (keyword == "point") {
      required = 6;
    } else if (keyword == "line") {
      required = 9;
      type = PrimitiveType::kLine;
    } else if (keyword == "plane") {
      required = 9;
      type = PrimitiveType::kPlane;
    } else {
      file.error_line = line_number;
      file.error = "unknown correspondence type '" + std::string(keyword) +
                   "' (expected point, line or plane)";
      return file;
    }
    if (count != required && count != required + 1) {
      file.error_line = line_number;
      file.error = "'" + std::string(keyword) + "' takes " + std::to_string(required) +
                   " numbers and an " + "optional weight, got " + std::to_string(count);
      return file;
    }
    Correspondence c;
    c.type = type;
    c.source_point = Eigen::Vector3d(numbers[0], numbers[1], numbers[2]);
    c.target_point = Eigen::Vector3d(numbers[3], numbers[4], numbers[5]);
    if (required == 9) c.target_direction = Eigen::Vector3d(numbers[6], numbers[7], numbers[8]);
    if (count == required + 1) c.weight = numbers[required];
    file.correspondences.push_back(c);
    file.line_numbers.push_back(line_number);
  }
  return file;
}

}  // namespace

CorrespondenceFile parseCorrespondences(std::istream& input) {
  std::ostringstream text;
  text << input.rdbuf();
  return parseText(text.str());
}

CorrespondenceFile readCorrespondenceFile(const std::string& path) {
  CorrespondenceFile file;
  std::error_code status;
  if (std::filesystem::is_directory(path, status)) {
    file.error = "cannot read file: it is a directory";
    return file;
  }
  errno = 0;
  std::ifstream stream(path, std::ios::binary);
  if (!stream) {
    file.error = "cannot open file";
    if (errno != 0) file.error += std::string(": ") + std::strerror(errno);
    return file;
  }
  return parseCorrespondences(stream);
}

std::string describeError(const std::string& path, const CorrespondenceFile& file) {
  return path + (file.error_line ? ":" + std::to_string(*file.error_line) : std::string()) + ": " +
         file.error;
}

void writeCorrespondences(std::ostream& output,
                          const std::vector<Correspondence>& correspondences) {
  const auto precision = output.precision(17);
  auto write = [&output](const Eigen::Vector3d& v) {
    output << ' ' << v.x() << ' ' << v.y() << ' ' << v.z();
  };
  for (const Correspondence& c : correspondences) {
    output << (c.type == PrimitiveType::kPoint  ? "point"
               : c.type == PrimitiveType::kLine ? "line"
                                                : "plane");
    write(c.source_point);
    write(c.target_point);
    if (c.type != PrimitiveType::kPoint) write(c.target_direction);
    if (c.weight != 1.0) output << ' ' << c.weight;
    output << '\n';
  }
  output.precision(precision);
}

}  // namespace certreg
