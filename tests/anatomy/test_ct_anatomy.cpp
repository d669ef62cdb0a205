// The CT anatomy pipeline on a synthetic head of known anatomy (a soft-tissue
// ball with a spherical bone shell), and on the shared real CT.
#include "headforge/anatomy/ct_anatomy.h"

#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "headforge/generic/generic_head.h"
#include "headforge/io/volume_io.h"
#include "anatomy/fixtures.h"
#include "helpers.h"

namespace headforge::anatomy {
namespace {

TEST(CtAnatomy, SphereHeadHasTheKnownThickness) {
  const double spacing = test::sanitized_build() ? 3.0 : 2.0;
  const Volume v = test::sphere_head(spacing);
  CtAnatomyOptions o;
  o.skin_iso = 500;
  o.bone_iso = 1500;
  o.smoothing_iterations = 0;
  const CtAnatomyResult r = build_ct_anatomy(v, nullptr, {}, o);
  EXPECT_GT(r.exosurface.num_faces(), 0);
  EXPECT_GT(r.thickness.measured, r.face.num_vertices() / 3);  // the back (±50°) is discarded
  // Measured values: 80 − 70 along (nearly) radial normals. Marching cubes
  // on linear-in-r ramps is exact to O(h²/R) ≈ 0.05 mm; the block-averaged
  // face mesh (4 mm voxels) has vertex normals within ~3° of radial, which
  // lengthens a 10 mm ray by ≤ 0.02 mm, and the 4 mm averaging of the ramp
  // shifts the skin by ≤ 0.1 mm. 0.4 mm leaves a margin over their sum.
  // Checked where a face would be (|z| < 45 mm, the sphere's middle band):
  // near the poles the cylindrical range map meets the skull at grazing
  // angles, as on a real skull's vertex, and rays from the skin there land
  // on the exosurface's rim (the method's known limit; seed 002 maps the face).
  int checked = 0;
  for (int vtx = 0; vtx < r.face.num_vertices(); ++vtx)
    if (r.thickness.source[vtx] == ThicknessSource::Measured && std::abs(r.face.V(vtx, 2)) < 45) {
      ++checked;
      EXPECT_NEAR(r.thickness.thickness[vtx], 10.0, 0.4) << vtx;
    }
  EXPECT_GT(checked, r.face.num_vertices() / 4);
  EXPECT_NEAR(r.thickness.median, 10.0, 0.4);
  // Constant thickness on a sphere inverts only prisms over marching-cubes
  // slivers (a near-degenerate outer triangle flips under a normal tilt of a
  // few degrees over 10 mm) and over the grazing pole rims: a few percent
  // (seed 002 saw 3–5 % on faces). The repair must remove all of them.
  EXPECT_LT(r.prisms.inverted_before, r.prisms.prisms.num_prisms() / 10);
  EXPECT_EQ(r.prisms.inverted_after, 0);
  // iso-values, skin, skull, range map, masks and membrane, outer skin,
  // face mesh, face to skin distance, thickness, tissue depth, prisms.
  ASSERT_EQ(r.seconds.size(), 11u);
  // The soft-tissue depth in the volume: the bone ramp (linear in r over
  // ±2 mm, iso 1500 at r = 70) is crossed 10 mm under the skin, to the
  // trilinear sampling's O(h²/R) and the face mesh's offset from the skin
  // (≤ 0.1 mm, above): 0.4 mm as for the thickness.
  // (The fixture's histogram is no CT's — its air is the value minimum —
  // so its soft-tissue mode is not checked here; test_skin_thickness does.)
  ASSERT_TRUE(r.tissue_levels.has_value());
  EXPECT_GT(r.tissue_depth.bone, r.face.num_vertices() / 2);
  EXPECT_EQ(r.tissue_depth.thin_bone, 0);  // no plate in this head
  EXPECT_NEAR(r.tissue_depth.median, 10.0, 0.4);
  // The face mesh is the skin isosurface at 4 mm voxels: it lies on the
  // skin to within the block averaging's shift (≤ 0.1 mm, above) plus the
  // chord error of 4 mm triangles on an 80 mm sphere (h²/8R ≈ 0.03 mm).
  EXPECT_LT(r.face_to_skin.face_to_skin.mean, 0.2);
  EXPECT_GT(r.outer_skin.outer_count, r.skin.num_vertices() * 9 / 10);
}

TEST(CtAnatomy, SharedCtGivesPlausibleFacialThickness) {
  HEADFORGE_REQUIRE_DATA(path, "ct/head_ct.nrrd");
  if (test::sanitized_build()) GTEST_SKIP() << "the full CT pipeline is too slow under the sanitizers";
  // One OpenMP thread: the suite runs tests two at a time on two cores, and
  // this run's parallel loops then only wait on each other (measured at
  // load 5: 28 s on one thread against 36 s on two). The same loops run
  // threaded in the sphere test above.
  omp_set_num_threads(1);
  const Volume v = io::read_volume(path);
  const generic::GenericHead head = generic::load_generic_head();
  CtAnatomyOptions o;
  o.generic_head = &head;
  const CtAnatomyResult r = build_ct_anatomy(v, nullptr, {}, o);
  // The generic head fitted to the CT skin is the face mesh, with its eye,
  // nostril and lower-jaw regions flagged and its landmarks carried over.
  ASSERT_TRUE(r.face_fit.has_value());
  EXPECT_EQ(r.face.num_faces(), head.control.num_faces() * 16);  // level 2
  EXPECT_GT(r.thickness.flagged, 500);
  EXPECT_EQ(r.landmark_thickness.size(), head.annotations.landmarks.size());
  // The silhouettes of the fitted head and the outer skin match to within
  // 10% (measured: 4.6%; a wrong orientation or the table in the scan gives
  // 17% or more).
  EXPECT_LT(r.face_fit->fit.initial.xor_score, 0.10);
  // The face mesh against the outer skin over the part it represents
  // (face_refine.h). Measured: ISD 4.0 mm as fitted, 0.49 mm after the
  // refinement, snap and unfolding (face → skin 0.09 mm, skin → face
  // 0.57 mm, mostly the metal-streak spikes at the mouth and the nostrils;
  // 0.98 mm when the unfolding smoothed 800 vertices over fans a faulty fold
  // test took for folded). 0.8 mm catches a refinement that stops pulling the
  // face onto the skin (the nose, the chin) or an unfolding that smooths it
  // off again, without failing on small changes of the fit.
  ASSERT_TRUE(r.face_to_skin_fitted.has_value());
  EXPECT_LT(r.face_to_skin.isd, 0.8);
  EXPECT_LT(r.face_to_skin.isd, 0.5 * r.face_to_skin_fitted->isd);
  EXPECT_LT(r.face_to_skin.face_to_skin.mean, 0.3);
  // The outer skin leaves out the table and the airway walls: measured 69%
  // of the skin's vertices.
  EXPECT_GT(r.outer_skin.outer_count, r.skin.num_vertices() / 2);
  EXPECT_LT(r.outer_skin.outer_count, r.skin.num_vertices() * 9 / 10);
  // Measured iso-values of this CT (data README): skin ≈ 550, bone ≈ 1400.
  EXPECT_NEAR(r.skin_iso, 550, 60);
  EXPECT_NEAR(r.bone_iso, 1400, 150);
  // Published adult facial soft-tissue depths lie between ~4 mm (nasion,
  // forehead) and ~25 mm (cheek, lips in thick-skinned faces); the median over
  // the measured skin (forehead, scalp, face) must fall inside that range.
  EXPECT_GT(r.thickness.median, 3.0);
  EXPECT_LT(r.thickness.median, 15.0);
  EXPECT_GT(r.thickness.measured, 3000);
  // Soft-tissue depth to bone at the named landmarks, against the adult
  // T-Table (Hona & Stephan 2024, pooled means ± SD in mm; docs/anatomy.md):
  // where the ray meets bone the depth lies within 3 SD of the mean (the
  // table's spread covers the living; this is a thin-skinned cadaver).
  // Measured: glabella 5.6, nasion 2.2, mid-philtrum 7.1, labrale superius
  // 6.1, inferius 4.6, pogonion 10.6, menton 5.7, zygion 5.2 / 8.9, gonion
  // 11.4 / 14.2. The rhinion's ray crosses the nasal wall (no value above
  // soft tissue: no nasal bones in this CT) into the nasal cavity: no depth.
  // The labrale inferius moves most with any change of the face mesh (its
  // ray runs along the lower lip: 1.7–36 mm over the variants tried).
  const std::map<std::string, std::pair<double, double>> published = {
      {"glabella", {5.5, 1.0}},        {"nasion", {6.0, 1.5}},          {"rhinion", {3.0, 1.0}},
      {"mid_philtrum", {11.5, 2.5}},   {"labrale_superius", {12.0, 3.0}}, {"labrale_inferius", {13.5, 3.0}},
      {"pogonion", {11.0, 2.5}},       {"menton", {7.0, 2.5}},          {"zygion_left", {7.5, 3.0}},
      {"zygion_right", {7.5, 3.0}},    {"gonion_left", {12.5, 6.0}},    {"gonion_right", {12.5, 6.0}}};
  int checked = 0;
  for (const LandmarkThickness& t : r.landmark_thickness) {
    const auto it = published.find(t.name);
    if (it == published.end()) continue;
    if (t.tissue.end != TissueDepthEnd::Bone && t.tissue.end != TissueDepthEnd::ThinBone) {
      EXPECT_TRUE(std::isnan(t.tissue.depth)) << t.name;
      continue;
    }
    ++checked;
    const auto [mean, sd] = it->second;
    EXPECT_NEAR(t.tissue.depth, mean, 3 * sd) << t.name;
  }
  EXPECT_GE(checked, 10);  // all but the rhinion (and at most one more) meet bone
  // The unfolding leaves no folded fan (measured: 33 before, all removed by
  // the smoothing phase) and the automatic repair leaves no inverted prism
  // (measured: 7,029 of 39,995 inverted before, 0 after).
  EXPECT_GT(r.prisms.inverted_before, 0);
  EXPECT_EQ(r.unfold.folded_after, 0);
  EXPECT_EQ(r.prisms.inverted_after, 0);
}

}  // namespace
}  // namespace headforge::anatomy
