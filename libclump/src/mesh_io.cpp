// SPDX-License-Identifier: GPL-3.0-or-later
// Mesh files in double precision: our own PLY, OBJ, OFF and STL readers and writers; assimp only as a
// fallback for other formats. Debian's assimp is a float build, and scans that sit ~500 units from the
// origin lose whole vertices when their coordinates pass through float32 (see the meshes README).
#include "clumpkit/clump/mesh.hpp"

#include "atomic_file.hpp"

#include <Eigen/Geometry>

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace clumpkit::clump {
namespace {

// ---------------------------------------------------------------------------------------------------
// A polygon soup as read from a file, before validation and welding.

struct Soup {
  std::vector<std::array<double, 3>> points;
  std::vector<std::array<std::int64_t, 3>> triangles;  // may be out of range until validated
  std::string units;                                   // from a "units" comment written by clumpkit
};

/// Fan-triangulates one polygon (corners in file order).
void addPolygon(Soup& soup, const std::vector<std::int64_t>& corners) {
  for (size_t k = 1; k + 1 < corners.size(); ++k)
    soup.triangles.push_back({corners[0], corners[k], corners[k + 1]});
}

std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

std::string readWholeFile(const std::string& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) throw Error(path + ": file not found");
  if (std::filesystem::is_directory(status)) throw Error(path + ": is a directory, not a mesh file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open for reading");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw Error(path + ": read error");
  std::string data = buffer.str();
  if (data.empty()) throw Error(path + ": file is empty");
  return data;
}

bool hasBinaryBytes(std::string_view data) {
  for (const char c : data) {
    const auto u = static_cast<unsigned char>(c);
    if (u == 0 || (u < 32 && u != '\n' && u != '\r' && u != '\t' && u != '\f' && u != '\v')) return true;
  }
  return false;
}

// ---------------------------------------------------------------------------------------------------
// Number parsing: std::from_chars is exact and ignores the locale.

bool parseDouble(std::string_view token, double& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const auto result = std::from_chars(token.data(), token.data() + token.size(), value);
  return result.ec == std::errc() && result.ptr == token.data() + token.size();
}

bool parseInteger(std::string_view token, std::int64_t& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const auto result = std::from_chars(token.data(), token.data() + token.size(), value);
  if (result.ec == std::errc() && result.ptr == token.data() + token.size()) return true;
  // Some writers put integral values in float notation ("3.0").
  double d = 0.0;
  if (!parseDouble(token, d) || d != std::floor(d) || std::abs(d) > 9e15) return false;
  value = static_cast<std::int64_t>(d);
  return true;
}

/// Splits text into lines ending in LF, CRLF or a bare CR.
std::vector<std::string_view> splitLines(std::string_view text) {
  std::vector<std::string_view> lines;
  size_t start = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\n' || text[i] == '\r') {
      lines.push_back(text.substr(start, i - start));
      if (text[i] == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      start = i + 1;
    }
  }
  if (start < text.size()) lines.push_back(text.substr(start));
  return lines;
}

std::vector<std::string_view> splitWords(std::string_view line) {
  std::vector<std::string_view> words;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    const size_t start = i;
    while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > start) words.push_back(line.substr(start, i - start));
  }
  return words;
}

/// Reads whitespace-separated tokens and counts lines (LF, CRLF or CR) for error messages.
class TokenScanner {
 public:
  TokenScanner(std::string_view text, size_t line) : text_(text), line_(line) {}
  bool next(std::string_view& token) {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) {
      if (text_[pos_] == '\n' ||
          (text_[pos_] == '\r' && (pos_ + 1 >= text_.size() || text_[pos_ + 1] != '\n')))
        ++line_;
      ++pos_;
    }
    if (pos_ >= text_.size()) return false;
    const size_t start = pos_;
    while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
    token = text_.substr(start, pos_ - start);
    return true;
  }
  size_t line() const { return line_; }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  size_t line_;
};

/// Recognises the "units X" comment clumpkit writes into the files it produces.
void readUnitsComment(std::string_view comment, Soup& soup) {
  const auto words = splitWords(comment);
  if (words.size() == 2 && words[0] == "units" && (words[1] == "m" || words[1] == "mm"))
    soup.units = words[1];
}

// ---------------------------------------------------------------------------------------------------
// PLY

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

bool plyTypeFromName(std::string_view name, PlyType& type) {
  static const std::pair<const char*, PlyType> names[] = {
      {"char", PlyType::Int8},      {"int8", PlyType::Int8},       {"uchar", PlyType::UInt8},
      {"uint8", PlyType::UInt8},    {"short", PlyType::Int16},     {"int16", PlyType::Int16},
      {"ushort", PlyType::UInt16},  {"uint16", PlyType::UInt16},   {"int", PlyType::Int32},
      {"int32", PlyType::Int32},    {"uint", PlyType::UInt32},     {"uint32", PlyType::UInt32},
      {"float", PlyType::Float32},  {"float32", PlyType::Float32}, {"double", PlyType::Float64},
      {"float64", PlyType::Float64}};
  for (const auto& [n, t] : names)
    if (name == n) {
      type = t;
      return true;
    }
  return false;
}

size_t plyTypeSize(PlyType type) {
  switch (type) {
    case PlyType::Int8:
    case PlyType::UInt8:
      return 1;
    case PlyType::Int16:
    case PlyType::UInt16:
      return 2;
    case PlyType::Int32:
    case PlyType::UInt32:
    case PlyType::Float32:
      return 4;
    case PlyType::Float64:
      return 8;
  }
  return 0;
}

bool plyTypeIsInteger(PlyType type) { return type != PlyType::Float32 && type != PlyType::Float64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::Float32;  // the item type for lists
  bool is_list = false;
  PlyType count_type = PlyType::UInt8;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

enum class PlyFormat { Ascii, BinaryLittle, BinaryBig };

/// Reads binary values with bounds checks; `where` describes the position for a truncation message.
class BinaryReader {
 public:
  BinaryReader(std::string_view data, size_t pos, bool big_endian)
      : data_(data), pos_(pos), big_(big_endian) {}
  bool read(PlyType type, double& value) {
    const size_t n = plyTypeSize(type);
    if (pos_ + n > data_.size()) return false;
    unsigned char bytes[8];
    std::memcpy(bytes, data_.data() + pos_, n);
    pos_ += n;
    if (big_ != hostIsBigEndian()) std::reverse(bytes, bytes + n);
    switch (type) {
      case PlyType::Int8:
        value = static_cast<std::int8_t>(bytes[0]);
        break;
      case PlyType::UInt8:
        value = bytes[0];
        break;
      case PlyType::Int16:
        value = load<std::int16_t>(bytes);
        break;
      case PlyType::UInt16:
        value = load<std::uint16_t>(bytes);
        break;
      case PlyType::Int32:
        value = load<std::int32_t>(bytes);
        break;
      case PlyType::UInt32:
        value = load<std::uint32_t>(bytes);
        break;
      case PlyType::Float32:
        value = load<float>(bytes);
        break;
      case PlyType::Float64:
        value = load<double>(bytes);
        break;
    }
    return true;
  }
  size_t position() const { return pos_; }

 private:
  template <typename T>
  static T load(const unsigned char* bytes) {
    T value;
    std::memcpy(&value, bytes, sizeof(T));
    return value;
  }
  static bool hostIsBigEndian() {
    const std::uint16_t probe = 1;
    unsigned char first = 0;
    std::memcpy(&first, &probe, 1);
    return first == 0;
  }
  std::string_view data_;
  size_t pos_;
  bool big_;
};

Soup readPly(const std::string& path, const std::string& data) {
  // The header's line ending is taken from the first line ("ply" + LF, CRLF or bare CR) and applied to
  // end_header too, so binary data that happens to start with 0x0A is not swallowed.
  if (data.size() < 4 || data.compare(0, 3, "ply") != 0 || (data[3] != '\n' && data[3] != '\r'))
    throw Error(path + ": not a PLY file (it does not start with the 'ply' magic line)");
  std::string eol = "\n";
  if (data[3] == '\r') eol = (data.size() > 4 && data[4] == '\n') ? "\r\n" : "\r";

  PlyFormat format = PlyFormat::Ascii;
  bool have_format = false;
  std::vector<PlyElement> elements;
  Soup soup;
  size_t pos = 3 + eol.size();
  size_t line_number = 1;
  size_t body = std::string::npos;
  while (pos < data.size()) {
    // Header lines end in the same terminator as the first one; tolerate LF-only lines in CR files too.
    size_t end = data.find_first_of("\r\n", pos);
    if (end == std::string::npos) break;
    const std::string_view line(data.data() + pos, end - pos);
    ++line_number;
    size_t next = end + 1;
    if (data[end] == '\r' && eol != "\r" && next < data.size() && data[next] == '\n') ++next;
    const auto words = splitWords(line);
    auto fail = [&](const std::string& what) {
      throw Error(path + ": PLY header line " + std::to_string(line_number) + ": " + what);
    };
    if (words.empty()) {
      pos = next;
      continue;
    }
    if (words[0] == "end_header") {
      body = next;
      break;
    }
    if (words[0] == "format") {
      if (words.size() < 2) fail("format without a value");
      if (words[1] == "ascii")
        format = PlyFormat::Ascii;
      else if (words[1] == "binary_little_endian")
        format = PlyFormat::BinaryLittle;
      else if (words[1] == "binary_big_endian")
        format = PlyFormat::BinaryBig;
      else
        fail("unknown format '" + std::string(words[1]) + "'");
      have_format = true;
    } else if (words[0] == "comment") {
      readUnitsComment(line.substr(line.find("comment") + 7), soup);
    } else if (words[0] == "obj_info") {
    } else if (words[0] == "element") {
      std::int64_t count = 0;
      if (words.size() != 3 || !parseInteger(words[2], count) || count < 0)
        fail("expected 'element NAME COUNT', got '" + std::string(line) + "'");
      elements.push_back({std::string(words[1]), static_cast<std::uint64_t>(count), {}});
    } else if (words[0] == "property") {
      if (elements.empty()) fail("property before any element");
      PlyProperty property;
      if (words.size() == 5 && words[1] == "list") {
        property.is_list = true;
        if (!plyTypeFromName(words[2], property.count_type) || !plyTypeIsInteger(property.count_type))
          fail("bad list count type '" + std::string(words[2]) + "'");
        if (!plyTypeFromName(words[3], property.type))
          fail("bad list item type '" + std::string(words[3]) + "'");
        property.name = words[4];
      } else if (words.size() == 3) {
        if (!plyTypeFromName(words[1], property.type))
          fail("unknown property type '" + std::string(words[1]) + "'");
        property.name = words[2];
      } else {
        fail("expected 'property TYPE NAME' or 'property list COUNT_TYPE ITEM_TYPE NAME'");
      }
      elements.back().properties.push_back(property);
    } else {
      fail("unknown keyword '" + std::string(words[0]) + "'");
    }
    pos = next;
  }
  if (body == std::string::npos)
    throw Error(path + ": PLY header has no end_header line (truncated or not a PLY)");
  if (!have_format) throw Error(path + ": PLY header has no format line");

  const PlyElement* vertex_element = nullptr;
  const PlyElement* face_element = nullptr;
  for (const auto& e : elements) {
    if (e.name == "vertex" && !vertex_element) vertex_element = &e;
    if (e.name == "face" && !face_element) face_element = &e;
  }
  if (!vertex_element) throw Error(path + ": PLY has no 'vertex' element");
  int xyz[3] = {-1, -1, -1};
  for (size_t p = 0; p < vertex_element->properties.size(); ++p) {
    const auto& property = vertex_element->properties[p];
    for (int axis = 0; axis < 3; ++axis)
      if (!property.is_list && property.name == std::string(1, static_cast<char>('x' + axis)))
        xyz[axis] = int(p);
  }
  if (xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0) throw Error(path + ": PLY vertex element lacks x, y or z");
  int index_property = -1;
  if (face_element) {
    for (size_t p = 0; p < face_element->properties.size(); ++p) {
      const auto& property = face_element->properties[p];
      if (property.is_list && (property.name == "vertex_indices" || property.name == "vertex_index"))
        index_property = int(p);
    }
    if (index_property < 0) throw Error(path + ": PLY face element has no vertex_indices list");
    if (!plyTypeIsInteger(face_element->properties[index_property].type))
      throw Error(path + ": PLY vertex_indices are not integers");
  }
  // Counts come from the file: reserve no more than its size could hold (reading reports truncation).
  soup.points.reserve(size_t(std::min<std::uint64_t>(vertex_element->count, data.size())));
  if (face_element) soup.triangles.reserve(size_t(std::min<std::uint64_t>(face_element->count, data.size())));

  std::vector<double> values;
  std::vector<std::int64_t> corners;
  if (format == PlyFormat::Ascii) {
    TokenScanner scanner(std::string_view(data).substr(body), line_number + 1);
    for (const auto& element : elements) {
      for (std::uint64_t item = 0; item < element.count; ++item) {
        auto where = [&] {
          return path + ": PLY line " + std::to_string(scanner.line()) + " (element '" + element.name + "' " +
                 std::to_string(item) + " of " + std::to_string(element.count) + ")";
        };
        values.assign(element.properties.size(), 0.0);
        for (size_t p = 0; p < element.properties.size(); ++p) {
          const auto& property = element.properties[p];
          std::string_view token;
          if (!property.is_list) {
            if (!scanner.next(token)) throw Error(where() + ": file ends early (truncated)");
            double value = 0.0;
            if (!parseDouble(token, value))
              throw Error(where() + ": property '" + property.name + "': cannot read '" + std::string(token) +
                          "' as a number");
            values[p] = value;
            continue;
          }
          std::int64_t count = 0;
          if (!scanner.next(token)) throw Error(where() + ": file ends early (truncated)");
          if (!parseInteger(token, count) || count < 0)
            throw Error(where() + ": bad list length '" + std::string(token) + "'");
          const bool is_index_list = &element == face_element && int(p) == index_property;
          if (is_index_list) corners.clear();
          for (std::int64_t k = 0; k < count; ++k) {
            if (!scanner.next(token)) throw Error(where() + ": file ends early (truncated)");
            if (is_index_list) {
              std::int64_t index = 0;
              if (!parseInteger(token, index))
                throw Error(where() + ": cannot read vertex index '" + std::string(token) + "'");
              corners.push_back(index);
            } else {
              double ignored = 0.0;
              if (!parseDouble(token, ignored))
                throw Error(where() + ": cannot read '" + std::string(token) + "' as a number");
            }
          }
          if (is_index_list) {
            if (count < 3) throw Error(where() + ": face has only " + std::to_string(count) + " vertices");
            addPolygon(soup, corners);
          }
        }
        if (&element == vertex_element)
          soup.points.push_back({values[xyz[0]], values[xyz[1]], values[xyz[2]]});
      }
    }
  } else {
    BinaryReader reader(data, body, format == PlyFormat::BinaryBig);
    for (const auto& element : elements) {
      // Fixed-size elements: check the whole block up front for a clear truncation message.
      const bool fixed = std::none_of(element.properties.begin(), element.properties.end(),
                                      [](const PlyProperty& p) { return p.is_list; });
      if (fixed) {
        size_t item_size = 0;
        for (const auto& p : element.properties) item_size += plyTypeSize(p.type);
        const double needed = double(item_size) * double(element.count);
        if (double(reader.position()) + needed > double(data.size()))
          throw Error(path + ": truncated: binary PLY element '" + element.name + "' needs " +
                      std::to_string(item_size * element.count) + " bytes from offset " +
                      std::to_string(reader.position()) + ", but the file has " +
                      std::to_string(data.size()) + " bytes");
      }
      for (std::uint64_t item = 0; item < element.count; ++item) {
        auto truncated = [&] {
          return Error(path + ": truncated: binary PLY ends inside element '" + element.name + "' (item " +
                       std::to_string(item) + " of " + std::to_string(element.count) + ", file has " +
                       std::to_string(data.size()) + " bytes)");
        };
        values.assign(element.properties.size(), 0.0);
        for (size_t p = 0; p < element.properties.size(); ++p) {
          const auto& property = element.properties[p];
          if (!property.is_list) {
            if (!reader.read(property.type, values[p])) throw truncated();
            continue;
          }
          double count_value = 0.0;
          if (!reader.read(property.count_type, count_value)) throw truncated();
          if (count_value < 0) throw Error(path + ": corrupt binary PLY: negative list length");
          const auto count = static_cast<std::int64_t>(count_value);
          const bool is_index_list = &element == face_element && int(p) == index_property;
          if (is_index_list) corners.clear();
          for (std::int64_t k = 0; k < count; ++k) {
            double value = 0.0;
            if (!reader.read(property.type, value)) throw truncated();
            if (is_index_list) corners.push_back(static_cast<std::int64_t>(value));
          }
          if (is_index_list) {
            if (count < 3)
              throw Error(path + ": PLY face " + std::to_string(item) + " has only " + std::to_string(count) +
                          " vertices");
            addPolygon(soup, corners);
          }
        }
        if (&element == vertex_element)
          soup.points.push_back({values[xyz[0]], values[xyz[1]], values[xyz[2]]});
      }
    }
  }
  return soup;
}

// ---------------------------------------------------------------------------------------------------
// OBJ

Soup readObj(const std::string& path, const std::string& data) {
  if (hasBinaryBytes(data)) throw Error(path + ": not a text OBJ file (it contains binary bytes)");
  Soup soup;
  std::vector<std::int64_t> corners;
  const auto lines = splitLines(data);
  for (size_t n = 0; n < lines.size(); ++n) {
    const auto words = splitWords(lines[n]);
    if (words.empty()) continue;
    auto fail = [&](const std::string& what) {
      throw Error(path + ": OBJ line " + std::to_string(n + 1) + ": " + what);
    };
    if (words[0] == "v") {
      if (words.size() < 4) fail("a vertex needs three coordinates");
      std::array<double, 3> p{};
      for (int k = 0; k < 3; ++k)
        if (!parseDouble(words[k + 1], p[k]))
          fail("cannot read coordinate '" + std::string(words[k + 1]) + "'");
      soup.points.push_back(p);
    } else if (words[0] == "f") {
      if (words.size() < 4) fail("a face needs at least three vertices");
      corners.clear();
      for (size_t k = 1; k < words.size(); ++k) {
        const auto slash = words[k].find('/');
        std::int64_t index = 0;
        if (!parseInteger(words[k].substr(0, slash), index) || index == 0)
          fail("bad vertex reference '" + std::string(words[k]) + "'");
        // 1-based; negative counts back from the vertices read so far.
        corners.push_back(index > 0 ? index - 1 : std::int64_t(soup.points.size()) + index);
        if (corners.back() < 0)
          fail("vertex reference '" + std::string(words[k]) + "' points before the first vertex");
      }
      addPolygon(soup, corners);
    } else if (words[0] == "#") {
      if (words.size() == 3) readUnitsComment(lines[n].substr(lines[n].find('#') + 1), soup);
    }
    // vt, vn, o, g, s, mtllib, usemtl, l, p, ...: not needed for the surface.
  }
  return soup;
}

// ---------------------------------------------------------------------------------------------------
// OFF

Soup readOff(const std::string& path, const std::string& data) {
  if (hasBinaryBytes(data)) throw Error(path + ": not a text OFF file (it contains binary bytes)");
  Soup soup;
  // Non-empty lines with comments removed; each keeps its 1-based line number.
  std::vector<std::pair<size_t, std::vector<std::string_view>>> lines;
  const auto raw = splitLines(data);
  for (size_t n = 0; n < raw.size(); ++n) {
    std::string_view line = raw[n];
    const auto hash = line.find('#');
    if (hash != std::string_view::npos) {
      if (lines.empty() || hash == 0) readUnitsComment(line.substr(hash + 1), soup);
      line = line.substr(0, hash);
    }
    auto words = splitWords(line);
    if (!words.empty()) lines.emplace_back(n + 1, std::move(words));
  }
  if (lines.empty()) throw Error(path + ": OFF file has no content");
  auto& first = lines.front().second;
  const std::string_view magic = first[0];
  if (magic.size() < 3 || magic.substr(magic.size() - 3) != "OFF")
    throw Error(path + ": not an OFF file (it does not start with 'OFF')");
  if (magic.find('n') != std::string_view::npos || magic.find('4') != std::string_view::npos)
    throw Error(path + ": only 3-D OFF is supported, not '" + std::string(magic) + "'");
  if (first.size() > 1 && first[1] == "BINARY") throw Error(path + ": binary OFF is not supported");
  // Counts follow on the same line or the next one.
  size_t at = 0;
  std::vector<std::string_view> counts(first.begin() + 1, first.end());
  if (counts.empty()) {
    if (lines.size() < 2) throw Error(path + ": OFF file ends before the vertex and face counts");
    at = 1;
    counts = lines[1].second;
  }
  std::int64_t nv = 0, nf = 0;
  if (counts.size() < 2 || !parseInteger(counts[0], nv) || !parseInteger(counts[1], nf) || nv < 0 || nf < 0)
    throw Error(path + ": OFF line " + std::to_string(lines[at].first) + ": expected 'VERTICES FACES EDGES'");
  ++at;
  if (std::uint64_t(nv) > data.size() || std::uint64_t(nf) > data.size())
    throw Error(path + ": OFF counts exceed the file size (truncated or corrupt)");
  if (lines.size() < at + std::uint64_t(nv) + std::uint64_t(nf))
    throw Error(path + ": truncated: OFF header says " + std::to_string(nv) + " vertices and " +
                std::to_string(nf) + " faces but the file has only " + std::to_string(lines.size() - at) +
                " data lines");
  for (std::int64_t i = 0; i < nv; ++i, ++at) {
    const auto& [line_number, words] = lines[at];
    std::array<double, 3> p{};
    if (words.size() < 3)
      throw Error(path + ": OFF line " + std::to_string(line_number) + ": vertex needs x y z");
    for (int k = 0; k < 3; ++k)
      if (!parseDouble(words[k], p[k]))
        throw Error(path + ": OFF line " + std::to_string(line_number) + ": cannot read coordinate '" +
                    std::string(words[k]) + "'");
    soup.points.push_back(p);
  }
  std::vector<std::int64_t> corners;
  for (std::int64_t i = 0; i < nf; ++i, ++at) {
    const auto& [line_number, words] = lines[at];
    auto fail = [&, ln = line_number](const std::string& what) {
      throw Error(path + ": OFF line " + std::to_string(ln) + ": " + what);
    };
    std::int64_t count = 0;
    if (!parseInteger(words[0], count) || count < 3) fail("a face needs a vertex count of at least 3");
    if (words.size() < size_t(count) + 1) fail("face lists fewer vertices than its count");
    corners.clear();
    for (std::int64_t k = 0; k < count; ++k) {
      std::int64_t index = 0;
      if (!parseInteger(words[k + 1], index))
        fail("cannot read vertex index '" + std::string(words[k + 1]) + "'");
      corners.push_back(index);
    }
    addPolygon(soup, corners);
  }
  return soup;
}

// ---------------------------------------------------------------------------------------------------
// STL

Soup readAsciiStl(const std::string& path, const std::string& data) {
  Soup soup;
  std::vector<std::int64_t> loop;
  bool in_loop = false;
  const auto lines = splitLines(data);
  for (size_t n = 0; n < lines.size(); ++n) {
    const auto words = splitWords(lines[n]);
    if (words.empty()) continue;
    auto fail = [&](const std::string& what) {
      throw Error(path + ": ASCII STL line " + std::to_string(n + 1) + ": " + what);
    };
    const auto& key = words[0];
    if (key == "solid" || key == "endsolid" || key == "facet" || key == "endfacet") continue;
    if (key == "outer") {
      if (in_loop) fail("'outer loop' inside a loop");
      in_loop = true;
      loop.clear();
    } else if (key == "vertex") {
      if (!in_loop) fail("vertex outside 'outer loop'");
      if (words.size() < 4) fail("vertex needs x y z");
      std::array<double, 3> p{};
      for (int k = 0; k < 3; ++k)
        if (!parseDouble(words[k + 1], p[k]))
          fail("cannot read coordinate '" + std::string(words[k + 1]) + "'");
      // Binary STL is float32, but decimal text may carry more digits (ours does): all are kept.
      loop.push_back(std::int64_t(soup.points.size()));
      soup.points.push_back(p);
    } else if (key == "endloop") {
      if (!in_loop) fail("'endloop' without 'outer loop'");
      if (loop.size() < 3) fail("a facet needs at least three vertices");
      addPolygon(soup, loop);
      in_loop = false;
    } else {
      fail("unexpected '" + std::string(key) + "' (not an ASCII STL keyword)");
    }
  }
  if (in_loop) throw Error(path + ": truncated: ASCII STL ends inside a facet");
  return soup;
}

Soup readStl(const std::string& path, const std::string& data) {
  // Binary STL is recognised by its size (84 + 50 n); many binary files also start with "solid".
  if (data.size() >= 84) {
    std::uint32_t n = 0;
    const auto* b = reinterpret_cast<const unsigned char*>(data.data() + 80);
    n = std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8 | std::uint32_t(b[2]) << 16 |
        std::uint32_t(b[3]) << 24;
    const std::uint64_t expected = 84 + 50 * std::uint64_t(n);
    if (data.size() == expected) {
      Soup soup;
      soup.points.reserve(3 * size_t(n));
      soup.triangles.reserve(n);
      for (std::uint32_t f = 0; f < n; ++f) {
        const char* record = data.data() + 84 + 50 * size_t(f);
        for (int corner = 0; corner < 3; ++corner) {
          std::array<double, 3> p{};
          for (int k = 0; k < 3; ++k) {
            std::uint32_t bits = 0;
            const auto* c = reinterpret_cast<const unsigned char*>(record + 12 + 12 * corner + 4 * k);
            bits = std::uint32_t(c[0]) | std::uint32_t(c[1]) << 8 | std::uint32_t(c[2]) << 16 |
                   std::uint32_t(c[3]) << 24;
            float value = 0.0f;
            std::memcpy(&value, &bits, 4);
            p[k] = value;
          }
          soup.points.push_back(p);
        }
        const auto base = std::int64_t(3 * f);
        soup.triangles.push_back({base, base + 1, base + 2});
      }
      const auto header_words = splitWords(std::string_view(data.data(), 80));
      for (size_t k = 0; k + 1 < header_words.size(); ++k)
        if (header_words[k] == "units" && (header_words[k + 1] == "m" || header_words[k + 1] == "mm"))
          soup.units = header_words[k + 1];
      return soup;
    }
    const size_t first = data.find_first_not_of(" \t\r\n");
    const bool solid = first != std::string::npos && data.compare(first, 5, "solid") == 0;
    if (!solid || hasBinaryBytes(data))
      throw Error(path + ": " + (data.size() < expected ? "truncated" : "corrupt") +
                  ": binary STL header says " + std::to_string(n) + " triangles (" +
                  std::to_string(expected) + " bytes) but the file has " + std::to_string(data.size()) +
                  " bytes");
    return readAsciiStl(path, data);
  }
  const size_t first = data.find_first_not_of(" \t\r\n");
  if (first == std::string::npos || data.compare(first, 5, "solid") != 0 || hasBinaryBytes(data))
    throw Error(path + ": truncated or not an STL file: " + std::to_string(data.size()) +
                " bytes, shorter than a binary STL header (84 bytes), and not ASCII STL");
  return readAsciiStl(path, data);
}

// ---------------------------------------------------------------------------------------------------
// Fallback: assimp (float precision) for the formats we do not read ourselves.

Soup readWithAssimp(const std::string& path) {
  const aiScene* scene = aiImportFile(
      path.c_str(), aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_PreTransformVertices);
  if (!scene) throw Error(path + ": cannot read the mesh: " + aiGetErrorString());
  Soup soup;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    const auto base = std::int64_t(soup.points.size());
    for (unsigned v = 0; v < mesh->mNumVertices; ++v)
      soup.points.push_back({mesh->mVertices[v].x, mesh->mVertices[v].y, mesh->mVertices[v].z});
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines carry no surface
      soup.triangles.push_back({base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]});
    }
  }
  aiReleaseImport(scene);
  return soup;
}

// ---------------------------------------------------------------------------------------------------

Mesh validatedMesh(const std::string& path, const Soup& soup) {
  if (soup.triangles.empty())
    throw Error(path +
                (soup.points.empty() ? ": no vertices and no faces (not a mesh)" : ": mesh has no faces"));
  Mesh mesh;
  mesh.V.resize(Eigen::Index(soup.points.size()), 3);
  for (size_t i = 0; i < soup.points.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(soup.points[i][k]))
        throw Error(path + ": vertex " + std::to_string(i) + " has " +
                    (std::isnan(soup.points[i][k]) ? "a NaN" : "an infinite") + " coordinate");
      mesh.V(Eigen::Index(i), k) = soup.points[i][k];
    }
  }
  mesh.F.resize(Eigen::Index(soup.triangles.size()), 3);
  const auto n = std::int64_t(soup.points.size());
  for (size_t f = 0; f < soup.triangles.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const std::int64_t index = soup.triangles[f][k];
      if (index < 0 || index >= n)
        throw Error(path + ": face " + std::to_string(f) + " refers to vertex " + std::to_string(index) +
                    ", out of range (the file has " + std::to_string(n) + " vertices)");
      mesh.F(Eigen::Index(f), k) = int(index);
    }
  }
  mesh.units = soup.units;
  return mesh;
}

// ---------------------------------------------------------------------------------------------------
// Writers

void appendNumber(std::string& out, double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);  // shortest exact round trip
  out.append(buffer, result.ptr);
}

void appendNumber(std::string& out, float value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

template <typename T>
void appendLittleEndian(std::string& out, T value) {
  unsigned char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  const std::uint16_t probe = 1;
  unsigned char first = 0;
  std::memcpy(&first, &probe, 1);
  if (first == 0) std::reverse(bytes, bytes + sizeof(T));
  out.append(reinterpret_cast<const char*>(bytes), sizeof(T));
}

Eigen::Vector3d faceNormal(const Mesh& mesh, Eigen::Index f) {
  const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                        c = mesh.V.row(mesh.F(f, 2));
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double length = n.norm();
  return length > 0 ? Eigen::Vector3d(n / length) : Eigen::Vector3d::Zero();
}

std::string stlText(const Mesh& mesh, bool ascii) {
  std::string out;
  if (ascii) {
    out += "solid clumpkit\n";
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
      const Eigen::Vector3d n = faceNormal(mesh, f);
      out += "facet normal";
      for (int k = 0; k < 3; ++k) out += ' ', appendNumber(out, float(n[k]));
      out += "\n outer loop\n";
      for (int c = 0; c < 3; ++c) {
        out += "  vertex";
        for (int k = 0; k < 3; ++k) out += ' ', appendNumber(out, mesh.V(mesh.F(f, c), k));
        out += '\n';
      }
      out += " endloop\nendfacet\n";
    }
    out += "endsolid clumpkit\n";
    return out;
  }
  std::string header = "clumpkit binary STL";
  if (!mesh.units.empty()) header += " units " + mesh.units;
  header.resize(80, ' ');
  out = header;
  appendLittleEndian(out, std::uint32_t(mesh.F.rows()));
  out.reserve(84 + 50 * size_t(mesh.F.rows()));
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d n = faceNormal(mesh, f);
    for (int k = 0; k < 3; ++k) appendLittleEndian(out, float(n[k]));
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) appendLittleEndian(out, float(mesh.V(mesh.F(f, c), k)));
    appendLittleEndian(out, std::uint16_t(0));
  }
  return out;
}

std::string objText(const Mesh& mesh) {
  std::string out = "# written by clumpkit\n";
  if (!mesh.units.empty()) out += "# units " + mesh.units + "\n";
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    out += 'v';
    for (int k = 0; k < 3; ++k) out += ' ', appendNumber(out, mesh.V(v, k));
    out += '\n';
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    out += "f " + std::to_string(mesh.F(f, 0) + 1) + ' ' + std::to_string(mesh.F(f, 1) + 1) + ' ' +
           std::to_string(mesh.F(f, 2) + 1) + '\n';
  return out;
}

std::string offText(const Mesh& mesh) {
  std::string out = "OFF\n";
  if (!mesh.units.empty()) out += "# units " + mesh.units + "\n";
  out += std::to_string(mesh.V.rows()) + ' ' + std::to_string(mesh.F.rows()) + " 0\n";
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    for (int k = 0; k < 3; ++k) {
      if (k) out += ' ';
      appendNumber(out, mesh.V(v, k));
    }
    out += '\n';
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    out += "3 " + std::to_string(mesh.F(f, 0)) + ' ' + std::to_string(mesh.F(f, 1)) + ' ' +
           std::to_string(mesh.F(f, 2)) + '\n';
  return out;
}

std::string plyText(const Mesh& mesh, bool ascii) {
  std::string out = "ply\nformat ";
  out += ascii ? "ascii 1.0\n" : "binary_little_endian 1.0\n";
  out += "comment written by clumpkit\n";
  if (!mesh.units.empty()) out += "comment units " + mesh.units + "\n";
  out += "element vertex " + std::to_string(mesh.V.rows()) + "\n";
  out += "property double x\nproperty double y\nproperty double z\n";
  out += "element face " + std::to_string(mesh.F.rows()) + "\n";
  out += "property list uchar int vertex_indices\nend_header\n";
  if (ascii) {
    for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
      for (int k = 0; k < 3; ++k) {
        if (k) out += ' ';
        appendNumber(out, mesh.V(v, k));
      }
      out += '\n';
    }
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
      out += "3 " + std::to_string(mesh.F(f, 0)) + ' ' + std::to_string(mesh.F(f, 1)) + ' ' +
             std::to_string(mesh.F(f, 2)) + '\n';
    return out;
  }
  out.reserve(out.size() + 24 * size_t(mesh.V.rows()) + 13 * size_t(mesh.F.rows()));
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v)
    for (int k = 0; k < 3; ++k) appendLittleEndian(out, mesh.V(v, k));
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    out += char(3);
    for (int k = 0; k < 3; ++k) appendLittleEndian(out, std::int32_t(mesh.F(f, k)));
  }
  return out;
}

}  // namespace

int weldIdenticalVertices(Mesh& mesh) {
  struct KeyHash {
    size_t operator()(const std::array<std::uint64_t, 3>& k) const {
      std::uint64_t h = 0x9e3779b97f4a7c15ull;
      for (const auto x : k) h = (h ^ x) * 0x100000001b3ull + (h >> 29);
      return size_t(h);
    }
  };
  std::unordered_map<std::array<std::uint64_t, 3>, int, KeyHash> first_index;
  first_index.reserve(size_t(mesh.V.rows()) * 2);
  std::vector<int> remap(size_t(mesh.V.rows()));
  std::vector<Eigen::Index> kept;
  kept.reserve(size_t(mesh.V.rows()));
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    std::array<std::uint64_t, 3> key{};
    for (int k = 0; k < 3; ++k) {
      const double x = mesh.V(v, k) + 0.0;  // -0.0 + 0.0 == +0.0: one key for both zeros
      std::memcpy(&key[k], &x, sizeof x);
    }
    const auto [it, inserted] = first_index.emplace(key, int(kept.size()));
    if (inserted) kept.push_back(v);
    remap[size_t(v)] = it->second;
  }
  const int removed = int(mesh.V.rows()) - int(kept.size());
  if (removed == 0) return 0;
  Eigen::MatrixX3d welded(Eigen::Index(kept.size()), 3);
  for (size_t i = 0; i < kept.size(); ++i) welded.row(Eigen::Index(i)) = mesh.V.row(kept[i]);
  mesh.V = std::move(welded);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) mesh.F(f, k) = remap[size_t(mesh.F(f, k))];
  return removed;
}

Mesh loadMesh(const std::string& path, const LoadOptions& options) {
  if (!options.units.empty() && options.units != "mm" && options.units != "m")
    throw Error(path + ": unknown unit '" + options.units + "' (use mm or m)");
  if (!std::isfinite(options.scale) || options.scale <= 0.0)
    throw Error(path + ": scale must be a positive finite number");
  const std::string ext = lowerExtension(path);
  Soup soup;
  if (ext == ".ply" || ext == ".obj" || ext == ".off" || ext == ".stl") {
    const std::string data = readWholeFile(path);
    if (ext == ".ply")
      soup = readPly(path, data);
    else if (ext == ".obj")
      soup = readObj(path, data);
    else if (ext == ".off")
      soup = readOff(path, data);
    else
      soup = readStl(path, data);
  } else {
    readWholeFile(path);  // the same missing/empty messages as for our own formats
    soup = readWithAssimp(path);
  }
  Mesh mesh = validatedMesh(path, soup);
  weldIdenticalVertices(mesh);
  if (options.scale != 1.0) {
    mesh.V *= options.scale;
    mesh.units.clear();  // the file's unit no longer applies
  }
  if (!options.units.empty()) mesh.units = options.units;
  return mesh;
}

void writeMesh(const Mesh& mesh, const std::string& path) { writeMesh(mesh, path, WriteOptions{}); }

void writeMesh(const Mesh& mesh, const std::string& path, const WriteOptions& options) {
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.F(f, k) < 0 || mesh.F(f, k) >= mesh.V.rows())
        throw Error(path + ": not written: face " + std::to_string(f) + " refers to a missing vertex");
  const std::string ext = lowerExtension(path);
  std::string content;
  if (ext == ".stl")
    content = stlText(mesh, options.ascii);
  else if (ext == ".obj")
    content = objText(mesh);
  else if (ext == ".ply")
    content = plyText(mesh, options.ascii);
  else if (ext == ".off")
    content = offText(mesh);
  else
    throw Error(path + ": cannot write mesh format '" + ext + "' (use .stl, .obj, .ply or .off)");
  detail::writeFileAtomically(path, content);
}

}  // namespace clumpkit::clump
