// .cao models: the shipped box, and errors that name the file and line.

#include "tracking/cao_model.h"

#include "../common/test_data.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace clearview {
namespace {

namespace fs = std::filesystem;

std::string write(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() / ("clearview_cao_" + name + ".cao");
  std::ofstream(p) << text;
  return p.string();
}

const char* kTetrahedron =
    "V1\n# points\n4\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n0\n0\n4\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n0\n0\n";

TEST(CaoModel, ShippedUnitBox) {
  const CaoModel m = loadCaoModel(test::dataFile("objects/box.cao"));
  ASSERT_EQ(m.points.size(), 8u);
  ASSERT_EQ(m.faces.size(), 6u);
  int up = 0;
  for (size_t f = 0; f < m.faces.size(); ++f) {
    EXPECT_NEAR(m.normals[f].norm(), 1.0, 1e-12);
    for (int i : m.faces[f])
      EXPECT_NEAR(m.normals[f].dot(m.points[i]), 0.5, 1e-12);  // outward, at 0.5
    up += m.normals[f].z() > 0.99;
  }
  EXPECT_EQ(up, 1);
}

TEST(CaoModel, OutwardNormalsWhateverTheWinding) {
  const CaoModel m = loadCaoModel(write("tetra", kTetrahedron));
  const Eigen::Vector3d centre(0.25, 0.25, 0.25);
  for (size_t f = 0; f < m.faces.size(); ++f)
    EXPECT_GT(m.normals[f].dot(m.points[m.faces[f][0]] - centre), 0.0);
}

void expectError(const std::string& name, const std::string& text, const std::string& fragment) {
  const std::string file = write(name, text);
  try {
    loadCaoModel(file);
    ADD_FAILURE() << name << ": no error";
  } catch (const CaoModelError& e) {
    EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(CaoModel, ErrorsNameFileLineAndFault) {
  expectError("header", "V2\n", ":1: expected the header V1");
  expectError("truncated", "V1\n4\n0 0 0\n1 0 0\n", "unexpected end of file, expecting a 3D point");
  expectError("coords", "V1\n4\n0 0\n", ":3: a 3D point needs 3 coordinates");
  expectError("number", "V1\n4\n0 0 x\n", ":3: 'x' is not a number");
  expectError("lines", "V1\n4\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n2\n", ":7: 3D lines are not supported");
  expectError("index", "V1\n4\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n0\n0\n4\n3 0 2 9\n",
              "point index 9 beyond the 4 points");
  expectError(
      "planar",
      "V1\n5\n0 0 0\n1 0 0\n1 1 0.2\n0 1 0\n0.5 0.5 -1\n0\n0\n5\n4 0 1 2 3\n3 0 1 4\n3 1 2 4\n3 2 3 4\n3 3 0 "
      "4\n0\n0\n",
      "face is not planar");
  expectError(
      "concave",
      "V1\n5\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n0.6 0.6 0.6\n0\n0\n4\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n0\n0\n",
      "not convex");
  // A face's vertex count at the largest long (overflowed in the count check), and a flat "solid" whose
  // four triangles all lie in one plane: it has no volume, yet was accepted and "occluded" every tick.
  const std::string square = "V1\n4\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0\n0\n4\n";
  expectError("overflow", square + "9223372036854775807 0 1 2\n",
              "a face is 'n i1 ... in' with n >= 3 indices");
  expectError("flat", square + "3 0 1 2\n3 0 2 3\n3 0 1 3\n3 1 2 3\n0\n0\n", "the model has no volume");
  expectError("count", "V1\n1000000000\n", "more than 100000 points");
  EXPECT_THROW(loadCaoModel("/nonexistent/model.cao"), CaoModelError);
}

}  // namespace
}  // namespace clearview
