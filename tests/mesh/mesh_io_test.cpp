// SPDX-License-Identifier: MIT
// lightslab::mesh: load_obj, load_gltf, load_mesh on the shipped models and on small files written
// here, and the closed generators of core/mesh.hpp. Expected counts and bounds come from the files
// themselves (their 'v'/'f' lines, the glTF accessors' counts and min/max), not from the loaders.
#include <lightslab/io/mesh.hpp>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <string>
#include <tuple>
#include <vector>

#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using lightslab::Error;
using lightslab::TriangleMesh;
using ::testing::HasSubstr;

const fs::path data_dir = LIGHTSLAB_TEST_DATA;

// --- independent geometry -----------------------------------------------------------------------

glm::dvec3 at(const TriangleMesh& m, std::uint32_t v) { return glm::dvec3(m.positions[v]); }

glm::dvec3 geometric_normal(const TriangleMesh& m, const std::array<std::uint32_t, 3>& t) {
  return glm::cross(at(m, t[1]) - at(m, t[0]), at(m, t[2]) - at(m, t[0]));
}

double signed_volume(const TriangleMesh& m) {  // divergence theorem, in double
  double v = 0.0;
  for (const auto& t : m.triangles) v += glm::dot(at(m, t[0]), glm::cross(at(m, t[1]), at(m, t[2]))) / 6.0;
  return v;
}

double area(const TriangleMesh& m) {
  double a = 0.0;
  for (const auto& t : m.triangles) a += 0.5 * glm::length(geometric_normal(m, t));
  return a;
}

// Empty when every directed edge, with vertices welded by position, occurs exactly once and its
// reverse exactly once: a closed, consistently oriented surface (each edge in exactly two triangles).
std::string closed_surface_defect(const TriangleMesh& m) {
  std::map<std::tuple<float, float, float>, int> weld;
  std::vector<int> id(m.positions.size());
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    const auto& p = m.positions[i];
    id[i] = weld.try_emplace({p.x, p.y, p.z}, static_cast<int>(weld.size())).first->second;
  }
  std::map<std::pair<int, int>, int> directed;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) ++directed[{id[t[k]], id[t[(k + 1) % 3]]}];
  for (const auto& [e, n] : directed) {
    if (n != 1) return "edge " + std::to_string(e.first) + "-" + std::to_string(e.second) + " occurs " + std::to_string(n) + " times";
    const auto r = directed.find({e.second, e.first});
    if (r == directed.end() || r->second != 1)
      return "edge " + std::to_string(e.first) + "-" + std::to_string(e.second) + " has no single reverse";
  }
  return {};
}

void expect_unit_normals(const TriangleMesh& m) {
  ASSERT_TRUE(m.has_normals());
  ASSERT_EQ(m.normals.size(), m.positions.size());
  for (std::size_t i = 0; i < m.normals.size(); ++i) EXPECT_NEAR(glm::length(m.normals[i]), 1.0f, 1e-5f) << "normal " << i;
}

void expect_vec3_near(const glm::vec3& a, const glm::vec3& b, float tol, const std::string& what = {}) {
  EXPECT_NEAR(a.x, b.x, tol) << what;
  EXPECT_NEAR(a.y, b.y, tol) << what;
  EXPECT_NEAR(a.z, b.z, tol) << what;
}

// --- files written by the tests -----------------------------------------------------------------

class MeshFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("lightslab-mesh-test-" + std::to_string(::getpid()) + "-" + info->test_suite_name() + "-" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  fs::path write_bytes(const std::string& name, const std::vector<unsigned char>& bytes) const {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    return p;
  }
  fs::path dir_;
};

// A binary buffer put together from typed arrays, each starting 4-byte aligned.
struct Bin {
  std::vector<unsigned char> bytes;
  template <class T>
  std::size_t add(const std::vector<T>& values) {
    while (bytes.size() % 4 != 0) bytes.push_back(0);
    const std::size_t offset = bytes.size();
    bytes.resize(offset + values.size() * sizeof(T));
    std::memcpy(bytes.data() + offset, values.data(), values.size() * sizeof(T));
    return offset;
  }
};

// A GLB container: header, JSON chunk (space padded), BIN chunk (zero padded).
std::vector<unsigned char> make_glb(std::string json, std::vector<unsigned char> bin) {
  while (json.size() % 4 != 0) json.push_back(' ');
  while (bin.size() % 4 != 0) bin.push_back(0);
  std::vector<unsigned char> out;
  auto u32 = [&](std::uint32_t v) {
    for (int k = 0; k < 4; ++k) out.push_back(static_cast<unsigned char>(v >> (8 * k)));
  };
  const auto total = static_cast<std::uint32_t>(12 + 8 + json.size() + (bin.empty() ? 0 : 8 + bin.size()));
  out.insert(out.end(), {'g', 'l', 'T', 'F'});
  u32(2);
  u32(total);
  u32(static_cast<std::uint32_t>(json.size()));
  out.insert(out.end(), {'J', 'S', 'O', 'N'});
  out.insert(out.end(), json.begin(), json.end());
  if (!bin.empty()) {
    u32(static_cast<std::uint32_t>(bin.size()));
    out.insert(out.end(), {'B', 'I', 'N', '\0'});
    out.insert(out.end(), bin.begin(), bin.end());
  }
  return out;
}

// The unit square in z = 0, counter-clockwise seen from +z.
const std::vector<float> square_xyz = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
const std::vector<float> square_up = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};

// One mesh (a square: POSITION accessor 0, NORMAL 1, uint8 indices 2 unless `indices` is empty)
// under the given nodes/scenes JSON, with its buffer in `bin_name` (or the GLB's BIN chunk when
// bin_name is empty).
std::string square_gltf(const Bin& bin, std::size_t pos, std::size_t nrm, std::size_t idx, std::size_t idx_count,
                        const std::string& nodes, const std::string& bin_name, const std::string& primitive_extra = "") {
  std::string uri = bin_name.empty() ? "" : ", \"uri\": \"" + bin_name + "\"";
  return R"({"asset": {"version": "2.0"},
 "buffers": [{"byteLength": )" + std::to_string(bin.bytes.size()) + uri + R"(}],
 "bufferViews": [
   {"buffer": 0, "byteOffset": )" + std::to_string(pos) + R"(, "byteLength": 48},
   {"buffer": 0, "byteOffset": )" + std::to_string(nrm) + R"(, "byteLength": 48},
   {"buffer": 0, "byteOffset": )" + std::to_string(idx) + R"(, "byteLength": )" + std::to_string(idx_count) + R"(}],
 "accessors": [
   {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]},
   {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
   {"bufferView": 2, "componentType": 5121, "count": )" + std::to_string(idx_count) + R"(, "type": "SCALAR"}],
 "meshes": [{"name": "square", "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2)" +
         primitive_extra + R"(}]}],
 )" + nodes + "}";
}

// --- the shipped models -----------------------------------------------------------------------

TEST(MeshData, BunnyObj) {
  // bunny.obj: 1839 'v' lines, 3674 'f' lines of 3 corners, no 'vn'; every vertex is used.
  const TriangleMesh m = lightslab::load_obj(data_dir / "bunny.obj");
  EXPECT_EQ(m.name, "bunny");
  EXPECT_EQ(m.vertex_count(), 1839u);
  EXPECT_EQ(m.triangle_count(), 3674u);
  EXPECT_FALSE(m.has_normals());
  const auto b = m.bounds();  // min and max of the 'v' lines
  expect_vec3_near(b.min, {-4.958475f, -0.003149f, -3.729833f}, 1e-5f, "min");
  expect_vec3_near(b.max, {4.94885f, 9.654748f, 3.810639f}, 1e-5f, "max");
}

TEST(MeshData, SuzanneObj) {
  // suzanne.obj: 7503 'v' lines, 14842 triangular 'f' lines, several shells (head, eyes).
  const TriangleMesh m = lightslab::load_mesh(data_dir / "suzanne.obj");
  EXPECT_EQ(m.vertex_count(), 7503u);
  EXPECT_EQ(m.triangle_count(), 14842u);
  EXPECT_FALSE(m.has_normals());
  const auto b = m.bounds();
  expect_vec3_near(b.min, {-0.9297301f, -0.6697948f, -0.5447863f}, 1e-5f, "min");
  expect_vec3_near(b.max, {0.9297301f, 0.6682492f, 0.5761335f}, 1e-5f, "max");
}

TEST(MeshData, BunnyGlbDraco) {
  const fs::path file = data_dir / "bunny.glb";
#if defined(LIGHTSLAB_HAVE_DRACO) && LIGHTSLAB_HAVE_DRACO
  static_assert(lightslab::mesh_io_has_draco);
  // The JSON chunk: indices accessor count 16944 (5648 triangles), POSITION and NORMAL count 2826,
  // POSITION min/max as below; the data itself is only in the Draco stream.
  const TriangleMesh m = lightslab::load_mesh(file);
  EXPECT_EQ(m.name, "bunny");
  EXPECT_EQ(m.triangle_count(), 16944u / 3);
  EXPECT_EQ(m.vertex_count(), 2826u);
  expect_unit_normals(m);
  const auto b = m.bounds();
  expect_vec3_near(b.min, {-0.9137707948684692f, -0.89104163646698f, -0.6963724493980408f}, 1e-4f, "min");
  expect_vec3_near(b.max, {0.9172143340110779f, 0.9398829340934753f, 0.6988642811775208f}, 1e-4f, "max");
  // Smooth normals agree with the surface: each triangle's geometric normal is on the side of its
  // vertices' normals (all but a few sliver triangles).
  std::size_t agree = 0;
  for (const auto& t : m.triangles) {
    const glm::dvec3 g = geometric_normal(m, t);
    const glm::dvec3 n = glm::dvec3(m.normals[t[0]] + m.normals[t[1]] + m.normals[t[2]]);
    agree += glm::dot(g, n) > 0.0 ? 1 : 0;
  }
  EXPECT_GT(static_cast<double>(agree), 0.99 * static_cast<double>(m.triangle_count()));
#else
  static_assert(!lightslab::mesh_io_has_draco);
  try {
    (void)lightslab::load_mesh(file);
    ADD_FAILURE() << "a Draco-compressed file loaded without Draco support";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr(file.string()));
    EXPECT_THAT(e.what(), HasSubstr("Draco-compressed"));
    EXPECT_THAT(e.what(), HasSubstr("no Draco support"));
  }
#endif
}

#if defined(LIGHTSLAB_HAVE_DRACO) && LIGHTSLAB_HAVE_DRACO
TEST(MeshData, BunnyObjAndGlbAreDifferentReductionsOfOneShape) {
  // Not the same mesh: 1839 vs 2826 vertices, and scaled and placed differently (the OBJ stands
  // on y = 0, about 10 units tall; the GLB is centred and about 1.8 units). Both are the Stanford
  // bunny with +y up, so the proportions of their bounds agree, to within 3%.
  const TriangleMesh obj = lightslab::load_mesh(data_dir / "bunny.obj");
  const TriangleMesh glb = lightslab::load_mesh(data_dir / "bunny.glb");
  EXPECT_NE(obj.vertex_count(), glb.vertex_count());
  const glm::vec3 eo = obj.bounds().max - obj.bounds().min, eg = glb.bounds().max - glb.bounds().min;
  EXPECT_NEAR(eo.x / eo.y, eg.x / eg.y, 0.03f * eg.x / eg.y);
  EXPECT_NEAR(eo.z / eo.y, eg.z / eg.y, 0.03f * eg.z / eg.y);
  EXPECT_GT(eo.y, 5.0f * eg.y);
}
#endif

// --- the generators of core/mesh.hpp ----------------------------------------------------------

TEST(MeshGenerators, IcosphereVolumeConvergesFromBelow) {
  const lightslab::Sphere s{{0.5f, -1.0f, 2.0f}, 2.0f};
  const double exact = 4.0 / 3.0 * std::numbers::pi * 8.0;
  double previous = std::numeric_limits<double>::infinity();
  for (unsigned k = 0; k <= 5; ++k) {
    const TriangleMesh m = lightslab::make_icosphere(s, k);
    EXPECT_EQ(m.triangle_count(), 20u << (2 * k));
    EXPECT_EQ(closed_surface_defect(m), "") << "subdivisions " << k;
    // Inscribed, so below the sphere; the relative error falls as 4^-k (0.39, 0.13, 0.034, ...).
    const double rel = (exact - signed_volume(m)) / exact;
    EXPECT_GT(rel, 0.0) << "subdivisions " << k;
    EXPECT_LT(rel, 0.6 / std::pow(4.0, k)) << "subdivisions " << k;
    EXPECT_LT(rel, previous / 3.0) << "subdivisions " << k;
    previous = rel;
  }
}

TEST(MeshGenerators, IcosphereFacesOutwardWithRadialNormals) {
  const lightslab::Sphere s{{0.5f, -1.0f, 2.0f}, 2.0f};
  const TriangleMesh m = lightslab::make_icosphere(s, 3);
  ASSERT_NO_THROW(m.validate());
  for (const auto& t : m.triangles) {
    const glm::dvec3 centroid = (at(m, t[0]) + at(m, t[1]) + at(m, t[2])) / 3.0;
    EXPECT_GT(glm::dot(geometric_normal(m, t), centroid - glm::dvec3(s.center)), 0.0);
  }
  expect_unit_normals(m);
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    EXPECT_NEAR(glm::length(m.positions[i] - s.center), s.radius, 1e-5f);
    expect_vec3_near(m.normals[i], (m.positions[i] - s.center) / s.radius, 1e-5f);
  }
  EXPECT_FALSE(lightslab::make_icosphere(s, 1, false).has_normals());
}

TEST(MeshGenerators, BoxIsClosedOutwardWithExactVolume) {
  const glm::vec3 lo{-1.0f, -0.5f, 0.25f}, hi{2.0f, 1.5f, 0.75f};
  const TriangleMesh m = lightslab::make_box(lo, hi);
  EXPECT_EQ(m.triangle_count(), 12u);
  EXPECT_EQ(closed_surface_defect(m), "");
  EXPECT_DOUBLE_EQ(signed_volume(m), 3.0 * 2.0 * 0.5);
  EXPECT_DOUBLE_EQ(area(m), 2.0 * (3.0 * 2.0 + 3.0 * 0.5 + 2.0 * 0.5));
  const glm::dvec3 c = 0.5 * (glm::dvec3(lo) + glm::dvec3(hi));
  for (const auto& t : m.triangles) {
    const glm::dvec3 centroid = (at(m, t[0]) + at(m, t[1]) + at(m, t[2])) / 3.0;
    EXPECT_GT(glm::dot(geometric_normal(m, t), centroid - c), 0.0);
  }
  expect_vec3_near(m.bounds().min, lo, 0.0f);
  expect_vec3_near(m.bounds().max, hi, 0.0f);
}

TEST(MeshGenerators, PrismIsClosedOutwardWithExactVolume) {
  const glm::vec2 a{0.0f, 0.0f}, b{2.0f, 0.0f}, c{0.5f, 1.5f};
  const TriangleMesh m = lightslab::make_prism(a, b, c, -0.25f, 1.75f);
  EXPECT_EQ(m.triangle_count(), 8u);
  EXPECT_EQ(closed_surface_defect(m), "");
  EXPECT_DOUBLE_EQ(signed_volume(m), 0.5 * 2.0 * 1.5 * 2.0);  // base area x height
  const glm::dvec3 centroid_solid(2.5 / 3.0, 0.5, 0.75);
  for (const auto& t : m.triangles) {
    const glm::dvec3 centroid = (at(m, t[0]) + at(m, t[1]) + at(m, t[2])) / 3.0;
    EXPECT_GT(glm::dot(geometric_normal(m, t), centroid - centroid_solid), 0.0);
  }
}

// --- OBJ files written here ---------------------------------------------------------------------

TEST_F(MeshFiles, ObjQuadIsTriangulatedKeepingItsWinding) {
  const TriangleMesh m = lightslab::load_obj(write("quad.obj", "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\nf 1 2 3 4\n"));
  EXPECT_EQ(m.name, "quad");
  EXPECT_EQ(m.vertex_count(), 4u);
  ASSERT_EQ(m.triangle_count(), 2u);
  EXPECT_DOUBLE_EQ(area(m), 2.0);
  for (const auto& t : m.triangles) EXPECT_GT(geometric_normal(m, t).z, 0.0);
}

TEST_F(MeshFiles, ObjConcavePolygonIsEarClipped) {
  // An L-shaped hexagon listed from (2,0): a fan from its first corner would leave the polygon.
  const TriangleMesh m = lightslab::load_obj(
      write("ell.obj", "v 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nv 0 0 0\nf 1 2 3 4 5 6\n"));
  ASSERT_EQ(m.triangle_count(), 4u);
  EXPECT_DOUBLE_EQ(area(m), 3.0);
  for (const auto& t : m.triangles) {
    EXPECT_GT(geometric_normal(m, t).z, 0.0);
    const glm::dvec3 centroid = (at(m, t[0]) + at(m, t[1]) + at(m, t[2])) / 3.0;
    EXPECT_FALSE(centroid.x > 1.0 && centroid.y > 1.0) << "triangle outside the L";
  }
}

TEST_F(MeshFiles, ObjVertexIsPositionNormalPair) {
  // Two faces share positions 1 and 3 but not normals: 6 distinct (v, vn) pairs. Normals are unit.
  const TriangleMesh m = lightslab::load_mesh(write("Pairs.OBJ",
                                                    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                                                    "vn 0 0 2\nvn 0 0.6 0.8\n"
                                                    "f 1//1 2//1 3//1\nf 1//2 3//2 4//2\n"));
  EXPECT_EQ(m.name, "Pairs");
  EXPECT_EQ(m.vertex_count(), 6u);
  ASSERT_EQ(m.triangle_count(), 2u);
  expect_unit_normals(m);
  for (auto v : m.triangles[0]) expect_vec3_near(m.normals[v], {0, 0, 1}, 1e-6f);
  for (auto v : m.triangles[1]) expect_vec3_near(m.normals[v], {0, 0.6f, 0.8f}, 1e-6f);
  expect_vec3_near(m.positions[m.triangles[1][1]], {1, 1, 0}, 0.0f);
}

TEST_F(MeshFiles, ObjWithNormalsOnSomeCornersOnlyHasNone) {
  const TriangleMesh m = lightslab::load_obj(
      write("mixed.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1 3 4\n"));
  EXPECT_FALSE(m.has_normals());
  EXPECT_EQ(m.vertex_count(), 4u);
  EXPECT_EQ(m.triangle_count(), 2u);
}

TEST_F(MeshFiles, ObjShapesAreMerged) {
  const TriangleMesh m = lightslab::load_obj(
      write("two.obj", "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no b\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf -3 -2 -1\n"));
  EXPECT_EQ(m.vertex_count(), 6u);
  ASSERT_EQ(m.triangle_count(), 2u);
  EXPECT_EQ(m.triangles[1], (std::array<std::uint32_t, 3>{3, 4, 5}));
}

TEST_F(MeshFiles, ObjErrorsNameTheFile) {
  struct Case {
    const char* name;
    const char* text;
    const char* says;
  };
  const Case cases[] = {
      {"zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "cannot parse OBJ"},
      {"range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "vertex index 9 out of range"},
      {"range_quad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 400\n", "out of range"},
      {"negative.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -7\n", "out of range"},
      {"normal_range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//5\n", "normal index 5 out of range"},
      {"empty.obj", "v 0 0 0\nv 1 0 0\n", "no triangles"},
      {"infinite.obj", "v 0 0 0\nv 1e999 0 0\nv 0 1 0\nf 1 2 3\n", "not finite"},
  };
  for (const Case& c : cases) {
    const fs::path p = write(c.name, c.text);
    try {
      (void)lightslab::load_mesh(p);
      ADD_FAILURE() << c.name << " loaded";
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), HasSubstr(p.string())) << c.name;
      EXPECT_THAT(e.what(), HasSubstr(c.says)) << c.name;
    }
  }
}

TEST_F(MeshFiles, MissingFileAndUnknownExtension) {
  const fs::path missing = dir_ / "missing.obj";
  for (auto load : {&lightslab::load_mesh, &lightslab::load_obj, &lightslab::load_gltf}) {
    try {
      (void)load(missing);
      ADD_FAILURE() << "a missing file loaded";
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), HasSubstr(missing.string()));
      EXPECT_THAT(e.what(), HasSubstr("does not exist"));
    }
  }
  const fs::path ply = write("cube.ply", "ply\n");
  try {
    (void)lightslab::load_mesh(ply);
    ADD_FAILURE() << "a .ply file loaded";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr(ply.string()));
    EXPECT_THAT(e.what(), HasSubstr("unknown mesh extension '.ply'"));
  }
}

// --- glTF files written here --------------------------------------------------------------------

TEST_F(MeshFiles, GltfNodeTransformsAndInstances) {
  Bin bin;
  const std::size_t pos = bin.add(square_xyz), nrm = bin.add(square_up);
  const std::size_t idx = bin.add(std::vector<std::uint8_t>{0, 1, 2, 0, 2, 3});
  bin.add(std::vector<std::uint8_t>{0, 0, 0, 0});
  write_bytes("square.bin", bin.bytes);
  // Node 0: T (1,2,3) with child node 1: R 90 degrees about z, S 2. Node 2: a matrix translating
  // by (10,0,0) (column-major) and mirroring x, the same mesh again.
  const std::string nodes = R"("nodes": [
     {"translation": [1, 2, 3], "children": [1]},
     {"rotation": [0, 0, 0.7071067811865476, 0.7071067811865476], "scale": [2, 2, 2], "mesh": 0},
     {"matrix": [-1,0,0,0, 0,1,0,0, 0,0,1,0, 10,0,0,1], "mesh": 0}],
   "scenes": [{"nodes": [0, 2]}], "scene": 0)";
  const fs::path p = write("square.gltf", square_gltf(bin, pos, nrm, idx, 6, nodes, "square.bin"));
  const TriangleMesh m = lightslab::load_mesh(p);
  ASSERT_EQ(m.vertex_count(), 8u);
  ASSERT_EQ(m.triangle_count(), 4u);
  expect_unit_normals(m);
  // First instance: p -> (1,2,3) + R(2p): (x,y) -> (-2y, 2x).
  const glm::vec3 first[4] = {{1, 2, 3}, {1, 4, 3}, {-1, 4, 3}, {-1, 2, 3}};
  const glm::vec3 second[4] = {{10, 0, 0}, {9, 0, 0}, {9, 1, 0}, {10, 1, 0}};
  for (int i = 0; i < 4; ++i) {
    expect_vec3_near(m.positions[static_cast<std::size_t>(i)], first[i], 1e-5f, "first instance");
    expect_vec3_near(m.positions[static_cast<std::size_t>(4 + i)], second[i], 1e-5f, "second instance");
  }
  // The mirror turns the triangles around so that they still face their normals (+z).
  for (const auto& t : m.triangles) {
    EXPECT_GT(geometric_normal(m, t).z, 0.0);
    for (auto v : t) expect_vec3_near(m.normals[v], {0, 0, 1}, 1e-6f);
  }
}

TEST_F(MeshFiles, GlbStripFanSparseAndNoIndices) {
  // One buffer, three primitives without indices: a strip and a fan of four vertices, and a
  // triangle list whose POSITION accessor is sparse (vertex 1 moved to z = 5). No normals anywhere.
  Bin bin;
  const std::size_t strip = bin.add(std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0});
  const std::size_t fan = bin.add(square_xyz);
  const std::size_t tri = bin.add(std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0});
  const std::size_t sparse_index = bin.add(std::vector<std::uint16_t>{1, 0});
  const std::size_t sparse_value = bin.add(std::vector<float>{1, 0, 5});
  const std::string json = R"({"asset": {"version": "2.0"},
   "buffers": [{"byteLength": )" + std::to_string(bin.bytes.size()) + R"(}],
   "bufferViews": [
     {"buffer": 0, "byteOffset": )" + std::to_string(strip) + R"(, "byteLength": 48},
     {"buffer": 0, "byteOffset": )" + std::to_string(fan) + R"(, "byteLength": 48},
     {"buffer": 0, "byteOffset": )" + std::to_string(tri) + R"(, "byteLength": 36},
     {"buffer": 0, "byteOffset": )" + std::to_string(sparse_index) + R"(, "byteLength": 2},
     {"buffer": 0, "byteOffset": )" + std::to_string(sparse_value) + R"(, "byteLength": 12}],
   "accessors": [
     {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"},
     {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
     {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC3",
      "sparse": {"count": 1, "indices": {"bufferView": 3, "componentType": 5123}, "values": {"bufferView": 4}}}],
   "meshes": [{"primitives": [
     {"attributes": {"POSITION": 0}, "mode": 5},
     {"attributes": {"POSITION": 1}, "mode": 6},
     {"attributes": {"POSITION": 2}},
     {"attributes": {"POSITION": 2}, "mode": 1}]}],
   "nodes": [{"mesh": 0}]})";
  const fs::path p = write_bytes("Strips.GLB", make_glb(json, bin.bytes));
  const TriangleMesh m = lightslab::load_mesh(p);
  EXPECT_EQ(m.name, "Strips");
  EXPECT_FALSE(m.has_normals());
  EXPECT_EQ(m.vertex_count(), 11u);  // the line primitive is skipped
  ASSERT_EQ(m.triangle_count(), 5u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_GT(geometric_normal(m, m.triangles[i]).z, 0.0) << "triangle " << i;
  expect_vec3_near(m.positions[m.triangles[4][1]], {1, 0, 5}, 0.0f, "sparse value");
  EXPECT_DOUBLE_EQ(area(m) - 0.5 * glm::length(geometric_normal(m, m.triangles[4])), 2.0);
}

TEST_F(MeshFiles, GltfPrimitivesWithoutNormalsGetThemWhenOthersHaveThem) {
  Bin bin;
  const std::size_t pos = bin.add(square_xyz), nrm = bin.add(square_up);
  const std::size_t idx = bin.add(std::vector<std::uint8_t>{0, 1, 2, 0, 2, 3});
  bin.add(std::vector<std::uint8_t>{0, 0, 0, 0});
  const std::string json = R"({"asset": {"version": "2.0"},
   "buffers": [{"byteLength": )" + std::to_string(bin.bytes.size()) + R"(}],
   "bufferViews": [{"buffer": 0, "byteOffset": )" + std::to_string(pos) + R"(, "byteLength": 48},
     {"buffer": 0, "byteOffset": )" + std::to_string(nrm) + R"(, "byteLength": 48},
     {"buffer": 0, "byteOffset": )" + std::to_string(idx) + R"(, "byteLength": 6}],
   "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"},
     {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
     {"bufferView": 2, "componentType": 5121, "count": 6, "type": "SCALAR"}],
   "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2},
                              {"attributes": {"POSITION": 0}, "indices": 2}]}],
   "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]})";
  const TriangleMesh m = lightslab::load_gltf(write_bytes("mixed.glb", make_glb(json, bin.bytes)));
  ASSERT_EQ(m.vertex_count(), 8u);
  expect_unit_normals(m);
  for (const auto& n : m.normals) expect_vec3_near(n, {0, 0, 1}, 1e-6f);
}

TEST_F(MeshFiles, GltfErrorsNameTheFile) {
  Bin bin;
  const std::size_t pos = bin.add(square_xyz), nrm = bin.add(square_up);
  const std::size_t idx = bin.add(std::vector<std::uint8_t>{0, 1, 2, 0, 2, 7});
  bin.add(std::vector<std::uint8_t>{0, 0, 0, 0});
  const std::string nodes = R"("nodes": [{"mesh": 0}])";
  struct Case {
    std::string name;
    std::string json;
    std::string says;
  };
  std::string past = square_gltf(bin, pos, nrm, idx, 6, nodes, "");
  past.replace(past.find("\"count\": 4"), 10, "\"count\": 5");  // POSITION: 5 x 12 bytes in a 48-byte view
  std::string cycle = square_gltf(bin, pos, nrm, idx, 3, R"("nodes": [{"mesh": 0, "children": [1]}, {"children": [0]}], "scenes": [{"nodes": [0]}])", "");
  const Case cases[] = {
      {"range.glb", square_gltf(bin, pos, nrm, idx, 6, nodes, ""), "index 7 (at 5) out of range for 4 vertices"},
      {"past.glb", past, "reach past bufferView 0"},
      {"mode.glb", square_gltf(bin, pos, nrm, idx, 3, nodes, "", R"(, "mode": 9)"), "unsupported primitive mode 9"},
      {"count.glb", square_gltf(bin, pos, nrm, idx, 4, nodes, ""), "4 indices is not a multiple of 3"},
      {"cycle.glb", cycle, "node hierarchy is not a tree"},
      {"meshopt.glb", square_gltf(bin, pos, nrm, idx, 3, nodes + R"(, "extensionsRequired": ["EXT_meshopt_compression"])", ""),
       "requires the glTF extension EXT_meshopt_compression"},
      {"empty.glb", square_gltf(bin, pos, nrm, idx, 3, R"("nodes": [{}])", ""), "no triangles"},
      {"broken.glb", "{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [", "cannot parse glTF"},
  };
  for (const Case& c : cases) {
    const fs::path p = write_bytes(c.name, make_glb(c.json, bin.bytes));
    try {
      (void)lightslab::load_mesh(p);
      ADD_FAILURE() << c.name << " loaded";
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), HasSubstr(p.string())) << c.name;
      EXPECT_THAT(e.what(), HasSubstr(c.says)) << c.name;
    }
  }
  // A .gltf whose external buffer is missing, and one that is not JSON at all.
  for (const auto& [name, text] : {std::pair<std::string, std::string>{"nobin.gltf", square_gltf(bin, pos, nrm, idx, 3, nodes, "nothere.bin")},
                                   std::pair<std::string, std::string>{"text.gltf", "this is not glTF"}}) {
    const fs::path p = write(name, text);
    try {
      (void)lightslab::load_mesh(p);
      ADD_FAILURE() << name << " loaded";
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), HasSubstr(p.string())) << name;
      EXPECT_THAT(e.what(), HasSubstr("cannot parse glTF")) << name;
    }
  }
}

TEST_F(MeshFiles, GltfDracoPrimitiveWithCorruptStream) {
  // A primitive in the Draco layout (accessors without bufferViews, the extension pointing at the
  // compressed bytes), with bytes that are no Draco stream.
  Bin bin;
  bin.add(std::vector<std::uint8_t>{'n', 'o', 't', ' ', 'd', 'r', 'a', 'c', 'o', '!', '!', '!'});
  const std::string json = R"({"asset": {"version": "2.0"},
   "extensionsUsed": ["KHR_draco_mesh_compression"], "extensionsRequired": ["KHR_draco_mesh_compression"],
   "buffers": [{"byteLength": 12}], "bufferViews": [{"buffer": 0, "byteLength": 12}],
   "accessors": [{"componentType": 5123, "count": 3, "type": "SCALAR"},
                 {"componentType": 5126, "count": 3, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}],
   "meshes": [{"primitives": [{"attributes": {"POSITION": 1}, "indices": 0,
     "extensions": {"KHR_draco_mesh_compression": {"bufferView": 0, "attributes": {"POSITION": 0}}}}]}],
   "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0})";
  const fs::path p = write_bytes("corrupt.glb", make_glb(json, bin.bytes));
  try {
    (void)lightslab::load_mesh(p);
    ADD_FAILURE() << "a corrupt Draco stream loaded";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr(p.string()));
    EXPECT_THAT(e.what(), HasSubstr("KHR_draco_mesh_compression"));
    if (lightslab::mesh_io_has_draco)
      EXPECT_THAT(e.what(), HasSubstr("Draco cannot decode it"));
    else
      EXPECT_THAT(e.what(), HasSubstr("no Draco support"));
  }
}

}  // namespace
