// Reading closed meshes from OBJ, PLY (ascii, binary little and big endian) and OFF files.
// Polygons are triangulated as fans. Vertices with bitwise equal positions are merged (OBJ and
// PLY exporters duplicate vertices along texture and normal seams), and the result must be
// closed: every edge used by an even number of triangles, or inside tests would be meaningless.
#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <string_view>
#include <unordered_map>

#include "idvr/error.hpp"
#include "idvr/mesh.hpp"

namespace idvr {

namespace {

// Counts beyond this are refused before anything is allocated for them.
constexpr std::uint64_t kMaxElements = 50'000'000;

class MeshReader {
 public:
  explicit MeshReader(std::filesystem::path path) : path_(std::move(path)) {}

  [[noreturn]] void fail(std::size_t line, const std::string& message) const {
    throw InputError(path_.string(), "line " + std::to_string(line), message);
  }
  [[noreturn]] void failField(const std::string& field, const std::string& message) const {
    throw InputError(path_.string(), field, message);
  }

  std::string readAll() const {
    std::ifstream in(path_, std::ios::binary);
    if (!in) failField("", "cannot open the mesh file");
    std::ostringstream buffer;
    buffer << in.rdbuf();
    if (in.bad()) failField("", "cannot read the mesh file");
    return std::move(buffer).str();
  }

  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// Splits text into lines (LF or CRLF), numbering from 1.
class LineCursor {
 public:
  explicit LineCursor(std::string_view text, std::size_t start = 0, std::size_t firstLine = 1)
      : text_(text), pos_(start), line_(firstLine - 1) {}

  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    const std::size_t end = text_.find('\n', pos_);
    const std::size_t stop = end == std::string_view::npos ? text_.size() : end;
    line = text_.substr(pos_, stop - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end == std::string_view::npos ? text_.size() : end + 1;
    ++line_;
    return true;
  }
  std::size_t lineNumber() const { return line_; }
  std::size_t position() const { return pos_; }

 private:
  std::string_view text_;
  std::size_t pos_;
  std::size_t line_;
};

std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    if (i >= line.size()) break;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    out.push_back(line.substr(start, i - start));
  }
  return out;
}

// Text before a '#' comment, without surrounding blanks.
std::string_view stripComment(std::string_view line) {
  const std::size_t hash = line.find('#');
  if (hash != std::string_view::npos) line = line.substr(0, hash);
  while (!line.empty() && (line.back() == ' ' || line.back() == '\t')) line.remove_suffix(1);
  while (!line.empty() && (line.front() == ' ' || line.front() == '\t')) line.remove_prefix(1);
  return line;
}

template <typename T>
bool parseNumber(std::string_view token, T& value) {
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, value);
  return ec == std::errc() && ptr == end;
}

double parseCoordinate(const MeshReader& reader, std::size_t line, std::string_view token) {
  double value = 0.0;
  if (!parseNumber(token, value))
    reader.fail(line, "expected a number, got '" + std::string(token) + "'");
  if (!std::isfinite(value)) reader.fail(line, "vertex coordinates must be finite");
  return value;
}

std::uint64_t parseCount(const MeshReader& reader, std::size_t line, std::string_view token,
                         const char* what) {
  std::uint64_t value = 0;
  if (!parseNumber(token, value))
    reader.fail(line,
                std::string("expected a ") + what + " count, got '" + std::string(token) + "'");
  if (value > kMaxElements)
    reader.fail(line, std::string("the file claims ") + std::to_string(value) + " " + what +
                          "; at most " + std::to_string(kMaxElements) + " are supported");
  return value;
}

std::string lineField(std::size_t line) { return "line " + std::to_string(line); }

// Appends the fan triangulation of a polygon given by 0-based indices, checking them; `where`
// names the line (or, in binary files, the record) for errors.
void addPolygon(const MeshReader& reader, const std::string& where,
                const std::vector<std::int64_t>& poly, std::size_t vertexCount,
                TriangleMesh& mesh) {
  if (poly.size() < 3)
    reader.failField(where, "a face needs at least 3 vertices, got " + std::to_string(poly.size()));
  for (const std::int64_t index : poly)
    if (index < 0 || std::uint64_t(index) >= vertexCount)
      reader.failField(where, "vertex index out of range (" + std::to_string(index) + " of " +
                                  std::to_string(vertexCount) + " vertices, counting from 0)");
  if (mesh.triangles.size() + poly.size() > kMaxElements)
    reader.failField(where, "more than " + std::to_string(kMaxElements) + " triangles");
  for (std::size_t i = 1; i + 1 < poly.size(); ++i)
    mesh.triangles.push_back({unsigned(poly[0]), unsigned(poly[i]), unsigned(poly[i + 1])});
}

// ---- OBJ ------------------------------------------------------------------------------------

TriangleMesh readObj(const MeshReader& reader, const std::string& text) {
  TriangleMesh mesh;
  LineCursor cursor(text);
  std::string_view raw;
  std::vector<std::int64_t> poly;
  while (cursor.next(raw)) {
    const std::size_t line = cursor.lineNumber();
    const auto t = tokens(stripComment(raw));
    if (t.empty()) continue;
    if (t[0] == "v") {
      if (t.size() < 4) reader.fail(line, "a vertex needs x, y and z");
      if (mesh.vertices.size() >= kMaxElements)
        reader.fail(line, "more than " + std::to_string(kMaxElements) + " vertices");
      mesh.vertices.push_back({parseCoordinate(reader, line, t[1]),
                               parseCoordinate(reader, line, t[2]),
                               parseCoordinate(reader, line, t[3])});
    } else if (t[0] == "f") {
      poly.clear();
      for (std::size_t i = 1; i < t.size(); ++i) {
        // "v", "v/vt", "v//vn" or "v/vt/vn": only the position index matters here.
        const std::string_view ref = t[i].substr(0, t[i].find('/'));
        std::int64_t index = 0;
        if (!parseNumber(ref, index) || index == 0)
          reader.fail(line, "bad vertex reference '" + std::string(t[i]) + "'");
        // Positive indices count from 1; negative ones back from the latest vertex.
        poly.push_back(index > 0 ? index - 1 : std::int64_t(mesh.vertices.size()) + index);
      }
      addPolygon(reader, lineField(line), poly, mesh.vertices.size(), mesh);
    }
    // Everything else (vt, vn, o, g, s, usemtl, mtllib, l, p, ...) carries no geometry of a
    // closed surface and is skipped.
  }
  return mesh;
}

// ---- OFF ------------------------------------------------------------------------------------

TriangleMesh readOff(const MeshReader& reader, const std::string& text) {
  LineCursor cursor(text);
  std::string_view raw;
  // Meaningful lines only (comments and blank lines skipped), with their numbers.
  auto nextTokens = [&](std::vector<std::string_view>& out) {
    while (cursor.next(raw)) {
      out = tokens(stripComment(raw));
      if (!out.empty()) return true;
    }
    return false;
  };
  std::vector<std::string_view> t;
  if (!nextTokens(t)) reader.fail(cursor.lineNumber(), "empty file, expected 'OFF'");
  // OFF and its variants with per-vertex colours, normals or texture coordinates (COFF, NOFF,
  // STOFF, ...): the first three numbers of a vertex line are its position either way.
  const std::string_view magic = t[0];
  if (magic.size() < 3 || magic.substr(magic.size() - 3) != "OFF" ||
      magic.find('4') != magic.npos || magic.find('n') != magic.npos)
    reader.fail(cursor.lineNumber(), "expected 'OFF', got '" + std::string(magic) + "'");
  t.erase(t.begin());
  if (t.empty() && !nextTokens(t))
    reader.fail(cursor.lineNumber(), "missing the vertex and face counts");
  std::size_t line = cursor.lineNumber();
  if (t.size() < 2) reader.fail(line, "expected vertex, face and edge counts");
  const std::uint64_t vertexCount = parseCount(reader, line, t[0], "vertices");
  const std::uint64_t faceCount = parseCount(reader, line, t[1], "faces");

  TriangleMesh mesh;
  mesh.vertices.reserve(std::min<std::uint64_t>(vertexCount, 1 << 20));
  for (std::uint64_t i = 0; i < vertexCount; ++i) {
    if (!nextTokens(t))
      reader.fail(cursor.lineNumber(), "file ends after " + std::to_string(i) + " of " +
                                           std::to_string(vertexCount) + " vertices");
    line = cursor.lineNumber();
    if (t.size() < 3) reader.fail(line, "a vertex needs x, y and z");
    mesh.vertices.push_back({parseCoordinate(reader, line, t[0]),
                             parseCoordinate(reader, line, t[1]),
                             parseCoordinate(reader, line, t[2])});
  }
  std::vector<std::int64_t> poly;
  for (std::uint64_t f = 0; f < faceCount; ++f) {
    if (!nextTokens(t))
      reader.fail(cursor.lineNumber(), "file ends after " + std::to_string(f) + " of " +
                                           std::to_string(faceCount) + " faces");
    line = cursor.lineNumber();
    std::uint64_t n = 0;
    if (!parseNumber(t[0], n)) reader.fail(line, "expected the vertex count of a face");
    if (t.size() < n + 1)
      reader.fail(line, "the face lists fewer than its " + std::to_string(n) + " vertices");
    poly.clear();
    for (std::uint64_t k = 0; k < n; ++k) {
      std::int64_t index = 0;
      if (!parseNumber(t[1 + k], index))
        reader.fail(line, "bad vertex index '" + std::string(t[1 + k]) + "'");
      poly.push_back(index);
    }
    addPolygon(reader, lineField(line), poly, mesh.vertices.size(), mesh);
  }
  return mesh;
}

// ---- PLY ------------------------------------------------------------------------------------

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

std::optional<PlyType> plyType(std::string_view name) {
  if (name == "char" || name == "int8") return PlyType::Int8;
  if (name == "uchar" || name == "uint8") return PlyType::UInt8;
  if (name == "short" || name == "int16") return PlyType::Int16;
  if (name == "ushort" || name == "uint16") return PlyType::UInt16;
  if (name == "int" || name == "int32") return PlyType::Int32;
  if (name == "uint" || name == "uint32") return PlyType::UInt32;
  if (name == "float" || name == "float32") return PlyType::Float32;
  if (name == "double" || name == "float64") return PlyType::Float64;
  return std::nullopt;
}

std::size_t plySize(PlyType type) {
  switch (type) {
    case PlyType::Int8:
    case PlyType::UInt8: return 1;
    case PlyType::Int16:
    case PlyType::UInt16: return 2;
    case PlyType::Int32:
    case PlyType::UInt32:
    case PlyType::Float32: return 4;
    case PlyType::Float64: return 8;
  }
  return 1;
}

struct PlyProperty {
  std::string name;
  bool isList = false;
  PlyType countType = PlyType::UInt8;
  PlyType type = PlyType::Float32;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
  std::size_t headerLine = 0;
};

enum class PlyFormat { Ascii, BinaryLittle, BinaryBig };

// Reads binary values in the file's byte order, failing with the element and record on
// truncation (a binary body has no lines).
class BinaryCursor {
 public:
  BinaryCursor(const MeshReader& reader, std::string_view data, bool bigEndian)
      : reader_(reader), data_(data), bigEndian_(bigEndian) {}

  double read(PlyType type, const PlyElement& element, std::uint64_t record) {
    const std::size_t size = plySize(type);
    if (data_.size() - pos_ < size)
      reader_.failField(element.name + " " + std::to_string(record),
                        "file ends inside the binary data (truncated after " +
                            std::to_string(record) + " of " + std::to_string(element.count) + " " +
                            element.name + " records)");
    unsigned char bytes[8];
    std::memcpy(bytes, data_.data() + pos_, size);
    pos_ += size;
    if (bigEndian_ != (std::endian::native == std::endian::big)) std::reverse(bytes, bytes + size);
    switch (type) {
      case PlyType::Int8: return double(std::int8_t(bytes[0]));
      case PlyType::UInt8: return double(bytes[0]);
      case PlyType::Int16: {
        std::int16_t v;
        std::memcpy(&v, bytes, 2);
        return v;
      }
      case PlyType::UInt16: {
        std::uint16_t v;
        std::memcpy(&v, bytes, 2);
        return v;
      }
      case PlyType::Int32: {
        std::int32_t v;
        std::memcpy(&v, bytes, 4);
        return v;
      }
      case PlyType::UInt32: {
        std::uint32_t v;
        std::memcpy(&v, bytes, 4);
        return v;
      }
      case PlyType::Float32: {
        float v;
        std::memcpy(&v, bytes, 4);
        return v;
      }
      case PlyType::Float64: {
        double v;
        std::memcpy(&v, bytes, 8);
        return v;
      }
    }
    return 0.0;
  }

 private:
  const MeshReader& reader_;
  std::string_view data_;
  std::size_t pos_ = 0;
  bool bigEndian_;
};

TriangleMesh readPly(const MeshReader& reader, const std::string& text) {
  LineCursor cursor(text);
  std::string_view raw;
  if (!cursor.next(raw) || stripComment(raw) != "ply") reader.fail(1, "expected 'ply'");
  std::optional<PlyFormat> format;
  std::vector<PlyElement> elements;
  bool ended = false;
  while (!ended && cursor.next(raw)) {
    const std::size_t line = cursor.lineNumber();
    const auto t = tokens(raw);
    if (t.empty() || t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "format") {
      if (t.size() < 2) reader.fail(line, "format needs a name");
      if (t[1] == "ascii")
        format = PlyFormat::Ascii;
      else if (t[1] == "binary_little_endian")
        format = PlyFormat::BinaryLittle;
      else if (t[1] == "binary_big_endian")
        format = PlyFormat::BinaryBig;
      else
        reader.fail(line, "unknown PLY format '" + std::string(t[1]) + "'");
    } else if (t[0] == "element") {
      if (t.size() < 3) reader.fail(line, "element needs a name and a count");
      PlyElement element;
      element.name = std::string(t[1]);
      element.count = parseCount(reader, line, t[2], element.name.c_str());
      element.headerLine = line;
      elements.push_back(std::move(element));
    } else if (t[0] == "property") {
      if (elements.empty()) reader.fail(line, "property before any element");
      PlyProperty property;
      if (t.size() >= 2 && t[1] == "list") {
        if (t.size() < 5) reader.fail(line, "list property needs count type, item type, name");
        const auto countType = plyType(t[2]), itemType = plyType(t[3]);
        if (!countType || !itemType) reader.fail(line, "unknown PLY type in list property");
        if (*countType == PlyType::Float32 || *countType == PlyType::Float64)
          reader.fail(line, "a list count must have an integer type");
        property = {std::string(t[4]), true, *countType, *itemType};
      } else {
        if (t.size() < 3) reader.fail(line, "property needs a type and a name");
        const auto type = plyType(t[1]);
        if (!type) reader.fail(line, "unknown PLY type '" + std::string(t[1]) + "'");
        property = {std::string(t[2]), false, PlyType::UInt8, *type};
      }
      elements.back().properties.push_back(std::move(property));
    } else if (t[0] == "end_header") {
      ended = true;
    } else {
      reader.fail(line, "unknown PLY header line '" + std::string(raw) + "'");
    }
  }
  if (!ended) reader.fail(cursor.lineNumber(), "file ends before 'end_header'");
  if (!format) reader.fail(cursor.lineNumber(), "no 'format' line in the header");

  const PlyElement* vertexElement = nullptr;
  const PlyElement* faceElement = nullptr;
  int coordinate[3] = {-1, -1, -1};
  int indexList = -1;
  for (const PlyElement& element : elements) {
    if (element.name == "vertex") {
      vertexElement = &element;
      for (std::size_t p = 0; p < element.properties.size(); ++p)
        for (int axis = 0; axis < 3; ++axis)
          if (element.properties[p].name == std::string(1, char('x' + axis))) {
            if (element.properties[p].isList)
              reader.fail(element.headerLine, "vertex coordinates cannot be lists");
            coordinate[axis] = int(p);
          }
      for (int axis = 0; axis < 3; ++axis)
        if (coordinate[axis] < 0)
          reader.fail(element.headerLine,
                      std::string("vertex has no property ") + char('x' + axis));
    } else if (element.name == "face") {
      faceElement = &element;
      for (std::size_t p = 0; p < element.properties.size(); ++p)
        if (element.properties[p].name == "vertex_indices" ||
            element.properties[p].name == "vertex_index")
          indexList = int(p);
      if (indexList < 0 || !element.properties[indexList].isList)
        reader.fail(element.headerLine, "face has no list property vertex_indices");
      const PlyType itemType = element.properties[indexList].type;
      if (itemType == PlyType::Float32 || itemType == PlyType::Float64)
        reader.fail(element.headerLine, "vertex indices must have an integer type");
    }
  }
  if (!vertexElement) reader.fail(cursor.lineNumber(), "no 'element vertex' in the header");
  if (!faceElement) reader.fail(cursor.lineNumber(), "no 'element face' in the header");

  TriangleMesh mesh;
  mesh.vertices.reserve(std::min<std::uint64_t>(vertexElement->count, 1 << 20));
  std::vector<std::int64_t> poly;
  std::vector<double> scalars;
  // One record's values: scalars in property order; the face's index list into poly.
  auto useRecord = [&](const PlyElement& element, const std::string& where) {
    if (&element == vertexElement) {
      glm::dvec3 v;
      for (int axis = 0; axis < 3; ++axis) {
        v[axis] = scalars[coordinate[axis]];
        if (!std::isfinite(v[axis])) reader.failField(where, "vertex coordinates must be finite");
      }
      mesh.vertices.push_back(v);
    } else if (&element == faceElement) {
      addPolygon(reader, where, poly, vertexElement->count, mesh);
    }
  };

  if (*format == PlyFormat::Ascii) {
    for (const PlyElement& element : elements) {
      for (std::uint64_t r = 0; r < element.count; ++r) {
        std::vector<std::string_view> t;
        while (cursor.next(raw)) {
          t = tokens(raw);
          if (!t.empty()) break;
        }
        const std::size_t line = cursor.lineNumber();
        if (t.empty())
          reader.fail(line, "file ends after " + std::to_string(r) + " of " +
                                std::to_string(element.count) + " " + element.name + " records");
        std::size_t next = 0;
        scalars.assign(element.properties.size(), 0.0);
        for (std::size_t p = 0; p < element.properties.size(); ++p) {
          const PlyProperty& property = element.properties[p];
          auto value = [&]() {
            if (next >= t.size()) reader.fail(line, "too few values for " + element.name);
            double v = 0.0;
            if (!parseNumber(t[next], v))
              reader.fail(line, "expected a number, got '" + std::string(t[next]) + "'");
            ++next;
            return v;
          };
          if (!property.isList) {
            scalars[p] = value();
            continue;
          }
          const double count = value();
          if (!(count >= 0.0 && count <= 1e6 && count == std::floor(count)))
            reader.fail(line, "bad list length " + std::to_string(count));
          if (int(p) == indexList && &element == faceElement) poly.clear();
          for (int k = 0; k < int(count); ++k) {
            const double item = value();
            if (int(p) == indexList && &element == faceElement) {
              if (item != std::floor(item)) reader.fail(line, "vertex indices must be integers");
              // Beyond 2^53 an index is not even exact as a double, and far beyond any count.
              if (!(std::fabs(item) <= 9007199254740992.0))
                reader.fail(line, "vertex index " + std::string(t[next - 1]) + " is out of range");
              poly.push_back(std::int64_t(item));
            }
          }
        }
        useRecord(element, lineField(line));
      }
    }
  } else {
    BinaryCursor binary(reader, std::string_view(text).substr(cursor.position()),
                        *format == PlyFormat::BinaryBig);
    for (const PlyElement& element : elements) {
      for (std::uint64_t r = 0; r < element.count; ++r) {
        scalars.assign(element.properties.size(), 0.0);
        for (std::size_t p = 0; p < element.properties.size(); ++p) {
          const PlyProperty& property = element.properties[p];
          if (!property.isList) {
            scalars[p] = binary.read(property.type, element, r);
            continue;
          }
          const double count = binary.read(property.countType, element, r);
          if (count < 0.0)
            reader.failField(element.name + " " + std::to_string(r), "negative list length");
          const bool isIndices = int(p) == indexList && &element == faceElement;
          if (isIndices) poly.clear();
          for (std::int64_t k = 0; k < std::int64_t(count); ++k) {
            const double item = binary.read(property.type, element, r);
            if (isIndices) poly.push_back(std::int64_t(item));
          }
        }
        useRecord(element, element.name + " " + std::to_string(r));
      }
    }
  }
  return mesh;
}

// ---- validation -----------------------------------------------------------------------------

void weldAndCheck(const MeshReader& reader, TriangleMesh& mesh) {
  if (mesh.triangles.empty()) reader.failField("", "the mesh has no faces");
  struct KeyHash {
    std::size_t operator()(const glm::dvec3& v) const {
      std::size_t h = 0;
      for (int a = 0; a < 3; ++a)
        h = h * 0x9E3779B97F4A7C15ull ^
            std::hash<std::uint64_t>()(std::bit_cast<std::uint64_t>(v[a] + 0.0));
      return h;
    }
  };
  std::unordered_map<glm::dvec3, unsigned, KeyHash> firstIndex;
  std::vector<unsigned> remap(mesh.vertices.size());
  std::vector<glm::dvec3> welded;
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const auto [it, inserted] = firstIndex.emplace(mesh.vertices[i], unsigned(welded.size()));
    if (inserted) welded.push_back(mesh.vertices[i]);
    remap[i] = it->second;
  }
  std::vector<glm::uvec3> triangles;
  triangles.reserve(mesh.triangles.size());
  for (const glm::uvec3& t : mesh.triangles) {
    const glm::uvec3 w(remap[t.x], remap[t.y], remap[t.z]);
    // A triangle with a repeated vertex has no area and uses its one real edge twice.
    if (w.x == w.y || w.y == w.z || w.z == w.x) continue;
    triangles.push_back(w);
  }
  if (triangles.empty()) reader.failField("", "every face of the mesh is degenerate");
  std::map<std::pair<unsigned, unsigned>, int> uses;
  for (const glm::uvec3& t : triangles)
    for (int e = 0; e < 3; ++e) {
      const unsigned a = t[e], b = t[(e + 1) % 3];
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  std::size_t open = 0;
  std::pair<unsigned, unsigned> example{0, 0};
  for (const auto& [edge, count] : uses)
    if (count % 2 != 0) {
      if (open++ == 0) example = edge;
    }
  if (open > 0)
    reader.failField("faces", "the mesh is not closed: " + std::to_string(open) +
                                  " edges belong to an odd number of faces (for example the "
                                  "edge between positions of vertices " +
                                  std::to_string(example.first) + " and " +
                                  std::to_string(example.second) + " after merging duplicates)");
  mesh.vertices = std::move(welded);
  mesh.triangles = std::move(triangles);
}

std::string lowerExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

}  // namespace

TriangleMesh readMesh(const std::filesystem::path& path) {
  const MeshReader reader(path);
  const std::string ext = lowerExtension(path);
  if (ext != ".obj" && ext != ".ply" && ext != ".off")
    reader.failField("", "unsupported mesh format '" + ext + "' (expected .obj, .ply or .off)");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) reader.failField("", "no such mesh file");
  const std::string text = reader.readAll();
  TriangleMesh mesh = ext == ".obj"   ? readObj(reader, text)
                      : ext == ".ply" ? readPly(reader, text)
                                      : readOff(reader, text);
  weldAndCheck(reader, mesh);
  return mesh;
}

}  // namespace idvr
