// readMesh: OBJ, PLY (ascii, binary little and big endian) and OFF round trips of meshes written
// here, and errors naming the file and line (or binary record) for malformed files.
#include <bit>
#include <charconv>
#include <cstring>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "idvr/error.hpp"
#include "idvr/mesh.hpp"
#include "mesh_checks.hpp"
#include "support/test_support.hpp"

namespace idvr {
namespace {

using test::closedAndOriented;
using test::signedVolume;

std::filesystem::path writeFile(const std::string& name, const std::string& contents) {
  const std::filesystem::path path = testOutputDir("mesh_io") / name;
  std::ofstream out(path, std::ios::binary);
  out << contents;
  return path;
}

std::string exact(double v) {
  char buffer[64];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, v);
  return std::string(buffer, end);
}

void expectSameMesh(const TriangleMesh& a, const TriangleMesh& b) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  ASSERT_EQ(a.triangles.size(), b.triangles.size());
  for (std::size_t i = 0; i < a.vertices.size(); ++i) ASSERT_EQ(a.vertices[i], b.vertices[i]) << i;
  for (std::size_t i = 0; i < a.triangles.size(); ++i)
    ASSERT_EQ(a.triangles[i], b.triangles[i]) << i;
}

// Expects readMesh to fail with an InputError naming the file and `field`, and a message
// containing `fragment`.
void expectError(const std::filesystem::path& path, const std::string& field,
                 const std::string& fragment) {
  try {
    readMesh(path);
    ADD_FAILURE() << path << " was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path.string());
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TriangleMesh sampleMesh() { return tessellateSphere({0.1, -2.0, 3.0}, 1.7, 0.1); }

TEST(ReadMesh, ObjRoundTripIsExact) {
  const TriangleMesh mesh = sampleMesh();
  std::string text = "# written by the test\nmtllib none.mtl\no sphere\n";
  for (const glm::dvec3& v : mesh.vertices)
    text += "v " + exact(v.x) + " " + exact(v.y) + " " + exact(v.z) + "\n";
  text += "\nvn 0 0 1\nvt 0.5 0.5\ns off\n";
  for (const glm::uvec3& t : mesh.triangles)
    text += "f " + std::to_string(t.x + 1) + " " + std::to_string(t.y + 1) + " " +
            std::to_string(t.z + 1) + "\n";
  expectSameMesh(readMesh(writeFile("sphere.obj", text)), mesh);
}

// A unit cube as quads, written in several index styles.
const char* kCubeCorners =
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n";

TEST(ReadMesh, ObjQuadsNegativeIndicesSlashFormsCommentsAndCrlf) {
  std::string text = std::string("# cube\r\n") + kCubeCorners +
                     "vt 0 0\nvn 0 0 -1\n\n"
                     "f 1/1/1 4/1/1 3/1/1 2/1/1   # bottom\r\n"
                     "f 5//1 6//1 7//1 8//1\n"
                     "f -8/1 -7/1 -3/1 -4/1\n"  // front (y = 0): 1 2 6 5
                     "  f 2 3 7 6\n"
                     "f 3 4 8 7\n"
                     "\tf 4 1 5 8\n";
  const TriangleMesh mesh = readMesh(writeFile("cube.obj", text));
  EXPECT_EQ(mesh.vertices.size(), 8u);
  EXPECT_EQ(mesh.triangles.size(), 12u);
  EXPECT_TRUE(closedAndOriented(mesh, true));
  EXPECT_NEAR(signedVolume(mesh), 1.0, 1e-15);
}

// The top face uses its own copies of the corners (as exporters do at texture seams). Welding
// compares positions, and -0 == 0: a copy written as "-0" is the same corner (its bits differ,
// so a hash of the bits alone would keep it apart and leave the cube open).
TEST(ReadMesh, ObjSeamDuplicatesAreMerged) {
  for (const std::string zero : {"0", "-0"}) {
    SCOPED_TRACE("seam copies with zeros written as " + zero);
    const std::string z = zero + " ";
    const std::string text =
        std::string(kCubeCorners) + "v " + z + z + "1\nv 1 " + z + "1\nv 1 1 1\nv " + z +
        "1 1\n"
        "f 1 4 3 2\nf 9 10 11 12\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";
    const TriangleMesh mesh = readMesh(writeFile("seam" + zero + ".obj", text));
    EXPECT_EQ(mesh.vertices.size(), 8u);
    EXPECT_TRUE(closedAndOriented(mesh, true));
  }
}

std::string plyHeader(const std::string& format, std::size_t vertices, std::size_t faces,
                      const std::string& vertexType) {
  return "ply\nformat " + format + " 1.0\ncomment test\nelement vertex " +
         std::to_string(vertices) + "\nproperty " + vertexType + " x\nproperty " + vertexType +
         " y\nproperty " + vertexType + " z\nproperty uchar red\nelement face " +
         std::to_string(faces) +
         "\nproperty list uchar int vertex_indices\nproperty int flags\n"
         "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n";
}

TEST(ReadMesh, PlyAsciiRoundTripWithExtraPropertiesAndElements) {
  const TriangleMesh mesh = sampleMesh();
  std::string text = plyHeader("ascii", mesh.vertices.size(), mesh.triangles.size(), "double");
  for (const glm::dvec3& v : mesh.vertices)
    text += exact(v.x) + " " + exact(v.y) + " " + exact(v.z) + " 255\n";
  for (const glm::uvec3& t : mesh.triangles)
    text +=
        "3 " + std::to_string(t.x) + " " + std::to_string(t.y) + " " + std::to_string(t.z) + " 7\n";
  text += "0 1\n";
  expectSameMesh(readMesh(writeFile("sphere_ascii.ply", text)), mesh);
}

template <typename T>
void appendBinary(std::string& out, T value, bool bigEndian) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if (bigEndian) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

// A binary PLY of `mesh` with vertex coordinates of `vertexType` (float, double, char, short).
std::string binaryPly(const TriangleMesh& mesh, bool bigEndian, const std::string& vertexType) {
  std::string out = plyHeader(bigEndian ? "binary_big_endian" : "binary_little_endian",
                              mesh.vertices.size(), mesh.triangles.size(), vertexType);
  for (const glm::dvec3& v : mesh.vertices) {
    for (int a = 0; a < 3; ++a) {
      if (vertexType == "float")
        appendBinary(out, float(v[a]), bigEndian);
      else if (vertexType == "char")
        appendBinary(out, std::int8_t(v[a]), bigEndian);
      else if (vertexType == "short")
        appendBinary(out, std::int16_t(v[a]), bigEndian);
      else
        appendBinary(out, v[a], bigEndian);
    }
    appendBinary(out, std::uint8_t(200), bigEndian);
  }
  for (const glm::uvec3& t : mesh.triangles) {
    appendBinary(out, std::uint8_t(3), bigEndian);
    for (int k = 0; k < 3; ++k) appendBinary(out, std::int32_t(t[k]), bigEndian);
    appendBinary(out, std::int32_t(-1), bigEndian);
  }
  appendBinary(out, std::int32_t(0), bigEndian);
  appendBinary(out, std::int32_t(1), bigEndian);
  return out;
}

TEST(ReadMesh, PlyBinaryRoundTrips) {
  const TriangleMesh mesh = sampleMesh();
  {
    SCOPED_TRACE("little endian double");
    expectSameMesh(readMesh(writeFile("sphere_le.ply", binaryPly(mesh, false, "double"))), mesh);
  }
  {
    SCOPED_TRACE("big endian double");
    expectSameMesh(readMesh(writeFile("sphere_be.ply", binaryPly(mesh, true, "double"))), mesh);
  }
  TriangleMesh rounded = mesh;
  // Through a volatile: GCC 12.2's SLP vectorizer at -O2 deletes a loop of
  // double(float(x)) round trips as if they were no-ops.
  for (glm::dvec3& v : rounded.vertices)
    for (int a = 0; a < 3; ++a) {
      volatile float f = float(v[a]);
      v[a] = f;
    }
  SCOPED_TRACE("little endian float");
  expectSameMesh(readMesh(writeFile("sphere_float.ply", binaryPly(mesh, false, "float"))), rounded);
}

// Integer coordinates are signed where the type is: a cube of corners -1 and 1 written as
// char (int8) and short (int16), both byte orders.
TEST(ReadMesh, PlyBinarySignedIntegerCoordinates) {
  const TriangleMesh cube = tessellateBox(glm::dvec3(-1.0), glm::dvec3(1.0));
  for (const std::string type : {"char", "short"}) {
    for (bool bigEndian : {false, true}) {
      SCOPED_TRACE(type + (bigEndian ? " big endian" : " little endian"));
      const std::string out = binaryPly(cube, bigEndian, type);
      expectSameMesh(readMesh(writeFile("cube_" + type + ".ply", out)), cube);
    }
  }
}

TEST(ReadMesh, OffRoundTripAndQuads) {
  const TriangleMesh mesh = sampleMesh();
  std::string text = "OFF\n# a comment\n\n" + std::to_string(mesh.vertices.size()) + " " +
                     std::to_string(mesh.triangles.size()) + " 0\n";
  for (const glm::dvec3& v : mesh.vertices)
    text += exact(v.x) + " " + exact(v.y) + " " + exact(v.z) + "\n";
  for (const glm::uvec3& t : mesh.triangles)
    text += "3 " + std::to_string(t.x) + " " + std::to_string(t.y) + " " + std::to_string(t.z) +
            " 0.5 0.5 0.5\n";
  expectSameMesh(readMesh(writeFile("sphere.off", text)), mesh);

  const std::string cube =
      "OFF 8 6 12\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
      "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7  # last\n";
  const TriangleMesh quads = readMesh(writeFile("cube.off", cube));
  EXPECT_EQ(quads.triangles.size(), 12u);
  EXPECT_TRUE(closedAndOriented(quads, true));
  EXPECT_NEAR(signedVolume(quads), 1.0, 1e-15);
}

TEST(ReadMesh, MalformedObjNamesTheLine) {
  const std::string faces = "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\n";
  expectError(writeFile("bad_index.obj", std::string(kCubeCorners) + faces + "f 4 1 5 9\n"),
              "line 14", "out of range");
  expectError(writeFile("bad_negative.obj", std::string(kCubeCorners) + "f -1 -2 -9\n"), "line 9",
              "out of range");
  expectError(writeFile("bad_zero.obj", std::string(kCubeCorners) + "f 0 1 2\n"), "line 9",
              "bad vertex reference");
  expectError(writeFile("bad_number.obj", "v 1 2 3\nv 1 x 3\n"), "line 2", "expected a number");
  expectError(writeFile("bad_short.obj", "v 1 2\n"), "line 1", "x, y and z");
  expectError(writeFile("bad_face.obj", std::string(kCubeCorners) + "f 1 2\n"), "line 9",
              "at least 3");
  expectError(writeFile("bad_nan.obj", "v 1 nan 3\n"), "line 1", "finite");
}

TEST(ReadMesh, EmptyOpenAndGarbageMeshesAreRejected) {
  expectError(writeFile("empty.obj", "# nothing\n\n"), "", "no faces");
  expectError(writeFile("points.obj", std::string(kCubeCorners)), "", "no faces");
  // A cube with its top missing is not closed.
  expectError(writeFile("open.obj", std::string(kCubeCorners) +
                                        "f 1 4 3 2\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n"),
              "faces", "not closed");
  std::string garbage;
  for (int i = 0; i < 300; ++i) garbage.push_back(char((i * 7919) % 251));
  expectError(writeFile("garbage.ply", garbage), "line 1", "expected 'ply'");
  expectError(writeFile("garbage.off", "hello world\n1 2 3\n"), "line 1", "expected 'OFF'");
  expectError(writeFile("cube.stl", "solid x\n"), "", "unsupported mesh format");
  try {
    readMesh(testOutputDir("mesh_io") / "missing.obj");
    ADD_FAILURE() << "a missing file was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.obj"), std::string::npos);
  }
}

TEST(ReadMesh, MalformedPlyAndOff) {
  const TriangleMesh mesh = tessellateBox({0, 0, 0}, {1, 1, 1});
  std::string binary = binaryPly(mesh, false, "double");
  // Cut inside the face records: face 5 of 12 is incomplete.
  const std::size_t header = binary.find("end_header\n") + 11;
  const std::size_t vertexBytes = 8 * (3 * 8 + 1);
  const std::size_t faceBytes = 1 + 3 * 4 + 4;
  expectError(
      writeFile("truncated.ply", binary.substr(0, header + vertexBytes + 5 * faceBytes + 6)),
      "face 5", "truncated");
  expectError(writeFile("truncated_vertices.ply", binary.substr(0, header + 20)), "vertex 0",
              "truncated");
  // An index past the vertex count inside a binary record.
  std::string badIndex = binary;
  const std::int32_t nine = 9;
  std::memcpy(&badIndex[header + vertexBytes + 2 * faceBytes + 1 + 4], &nine, 4);
  expectError(writeFile("bad_index.ply", badIndex), "face 2", "out of range");

  std::string ascii = plyHeader("ascii", 8, 12, "float");
  for (const glm::dvec3& v : mesh.vertices)
    ascii += exact(v.x) + " " + exact(v.y) + " " + exact(v.z) + " 1\n";
  const std::size_t headerLines = 15;
  std::string badAscii = ascii + "3 0 1 x 0\n";
  expectError(writeFile("bad_ascii.ply", badAscii), "line " + std::to_string(headerLines + 8 + 1),
              "expected a number");
  // Found by the mesh fuzzer: an index far beyond any integer type was cast to one.
  expectError(writeFile("huge_index_ascii.ply", ascii + "3 0 1 277777777777777777773 0\n"),
              "line " + std::to_string(headerLines + 8 + 1), "out of range");
  expectError(writeFile("short_ascii.ply", ascii + "3 0 1 2 0\n"),
              "line " + std::to_string(headerLines + 8 + 1), "file ends");
  expectError(writeFile("huge.ply", "ply\nformat ascii 1.0\nelement vertex 60000000\n"), "line 3",
              "at most 50000000");
  expectError(writeFile("noformat.ply", "ply\nelement vertex 1\nend_header\n"), "line 3", "format");
  expectError(writeFile("huge.off", "OFF\n10 60000001 0\n"), "line 2", "at most 50000000");
  expectError(writeFile("short.off", "OFF\n8 6 0\n0 0 0\n1 0 0\n"), "line 4", "file ends after 2");
  expectError(writeFile("bad_index.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"), "line 6",
              "out of range");
}

}  // namespace
}  // namespace idvr
