#pragma once
// The generic head's control mesh: a coarse, exactly mirror-symmetric
// triangle mesh computed from the ICT skin surface, closed the way a range
// scanner sees a person with a closed mouth (eye openings capped on the
// eyeball surface, lips meeting along a lip line, one boundary loop at a
// horizontal neck cut).
//
// How it is made (build_control_mesh), on the dense ICT skin in millimetres:
//  1. Half surface: the ICT skin faces with every corner at x >= 0 (ICT has an
//     exact midline of vertices at x = 0 and no edge crossing it).
//  2. Mouth: ICT's lips are rings of quads around the mouth opening. The
//     rings inside ring K (the ring whose upper and lower halves lie closest
//     together: where the lips touch) are removed, and ring K is zipped: each
//     upper-lip vertex is merged with its lower-lip partner at their midpoint.
//     The merged vertices form the lip line.
//  3. Eye: the left eye opening is filled by concentric rings projected onto
//     the ICT eyeball along the viewing direction (−Z).
//  4. Neck: the surface is clipped by the plane y = chin − neck_cut_below_chin.
//  5. Remeshing: CGAL isotropic remeshing (Botsch & Kobbelt 2004), zone by
//     zone with one target edge length each (scalp and neck, face, ears),
//     coarsest first, with constrained polylines that the result keeps as
//     edges: the midline, the neck cut, the lip line, the eye rims, the zone
//     borders. Vertices are projected back onto the dense half surface;
//     midline vertices get x = 0 and neck vertices y = cut exactly.
//  6. Mirror: the half is reflected in x = 0 and welded along the midline.
// Every step is deterministic (no randomness; CGAL runs single-threaded).
#include <array>
#include <vector>

#include "headforge/core/mesh.h"
#include "headforge/generic/ict_source.h"

namespace headforge::generic {

/// How build_control_mesh makes the mesh. Lengths in millimetres.
struct ControlMeshOptions {
  /// The neck cut plane lies this far below the chin (ICT landmark 8,
  /// gnathion/menton region): y_cut = y_chin − neck_cut_below_chin. 45 mm
  /// keeps the upper neck (as a scanner sees it above the collar) and lies
  /// above ICT's lowest neck vertex at the back (−148.8 mm).
  double neck_cut_below_chin = 45.0;
  /// Mouth ring (counted from ICT's mouth opening) at which the lips are
  /// zipped; −1 chooses the ring whose paired upper/lower vertices are
  /// closest (largest pair distance smallest) among rings 1..10.
  int mouth_zip_ring = -1;
  /// Target edge lengths of the remeshing zones.
  double scalp_edge_length = 15.0;  ///< scalp, back of the head, neck
  double face_edge_length = 10.0;    ///< the face (ICT face part)
  double feature_edge_length = 6.0; ///< eyes and lips
  double ear_edge_length = 5.0;     ///< ears (their folds are millimetres deep)
  /// Remeshing iterations per zone and tangential relaxation steps per iteration.
  int iterations = 6;
  int relaxation_steps = 2;
  /// Final pass over the whole half (flips and relaxation only).
  int final_smoothing_iterations = 2;
  /// Largest valence allowed; edges around vertices above it are flipped
  /// (quality permitting) after remeshing.
  int max_valence = 9;
};

/// Quality and fidelity of a control mesh.
struct ControlMeshDiagnostics {
  int num_vertices = 0;
  int num_faces = 0;
  int num_midline_vertices = 0;
  int num_boundary_loops = 0;
  int num_components = 0;
  bool manifold = false;
  /// Fraction of triangles whose smallest angle is at least 15 degrees.
  double fraction_min_angle_ge_15 = 0.0;
  double min_angle_deg = 0.0;
  int min_valence = 0;  ///< over interior vertices and boundary vertices alike
  int max_valence = 0;
  int degenerate_faces = 0;  ///< area below 1e-12 of the squared diagonal
  /// Faces folded over a neighbour: normals more than 150 degrees apart
  /// (a flipped triangle; creases of the face such as the lip line and the
  /// nostril rims stay below).
  int folded_faces = 0;
  /// Edges whose faces' normals are more than 90 degrees apart (sharp creases).
  int crease_edges = 0;
  /// max_i |V(mirror(i)) − reflect(V(i))| divided by the bounding-box diagonal.
  double max_mirror_error = 0.0;
  /// Distances from the ICT skin vertices above the neck cut to the mesh (mm).
  double fidelity_mean = 0.0;
  double fidelity_max = 0.0;
  int fidelity_max_vertex = -1;  ///< ICT index of the farthest vertex
  double ear_fidelity_mean = 0.0;
  double ear_fidelity_max = 0.0;
  /// The same over the vertices a scanner sees, i.e. without the inner lip
  /// surfaces removed when the mouth is zipped.
  double visible_fidelity_mean = 0.0;
  double visible_fidelity_max = 0.0;
  int visible_fidelity_max_vertex = -1;
  int num_ict_vertices_measured = 0;
  int num_ict_ear_vertices = 0;
};

/// The control mesh and what the rest of the library needs to know about it.
struct ControlMesh {
  /// Vertices in millimetres, ICT axes (+Y up, +Z the face direction, +X the
  /// subject's left), ICT's origin; triangles counter-clockwise from outside.
  TriMesh mesh;
  /// mirror[i]: the vertex at the reflection (x → −x) of vertex i; midline
  /// vertices (x = 0) map to themselves.
  std::vector<int> mirror;
  std::vector<VertexOrigin> origin;
  /// The neck boundary, ordered along the boundary (every vertex has y = neck_cut_y).
  std::vector<int> neck_loop;
  double neck_cut_y = 0.0;
  /// Mesh edges along which the upper and lower lips meet, from the right
  /// mouth corner to the left one.
  std::vector<std::array<int, 2>> lip_line_edges;
  /// Mouth corners (right, left), ends of the lip line.
  std::array<int, 2> mouth_corners{-1, -1};
  /// Edges of the left and right eye rims (eyelid margins, where the caps meet the skin).
  std::vector<std::array<int, 2>> left_eye_rim_edges;
  std::vector<std::array<int, 2>> right_eye_rim_edges;
  /// ICT skin vertices removed with the inner lip surfaces when the mouth was zipped.
  std::vector<int> ict_inner_lip_vertices;
  /// The ring at which the mouth was zipped.
  int mouth_zip_ring = -1;
  ControlMeshDiagnostics diagnostics;
};

/// Builds the control mesh from the ICT head (see the file comment) and
/// evaluates it against the ICT skin. Throws InvalidInput when the ICT head
/// lacks the expected structure (four skin boundary loops, rings of quads
/// around the mouth), ProcessingError if remeshing leaves a non-manifold or
/// asymmetric result.
ControlMesh build_control_mesh(const IctHead& ict, const ControlMeshOptions& options = {});

/// The mesh as stored in the asset file: the control mesh with its mirror map
/// and vertex origins as per-vertex scalars "mirror" and "origin" (values of
/// VertexOrigin), which the PLY writer keeps as double properties.
TriMesh control_mesh_asset(const ControlMesh& control);

/// ICT skin vertices of the ears (|x| beyond the head's side at ear height,
/// between the front of the tragus and the back of the helix).
std::vector<char> ict_ear_vertices(const IctHead& ict);

/// ICT skin vertices inside the mouth zip ring (the inner lip surfaces that
/// closing the mouth removes); `mouth_zip_ring` as in ControlMeshOptions.
std::vector<int> ict_inner_lip_vertices(const IctHead& ict, int mouth_zip_ring = -1);

/// The mirror map of a mesh recomputed from positions: mirror[i] is the
/// vertex closest to the reflection of vertex i, or −1 if none lies within
/// `tolerance` (absolute, mesh units).
std::vector<int> mirror_map_from_positions(const TriMesh& mesh, double tolerance);

/// Quality (counts, angles, valences, degenerate and folded faces, mirror
/// error) of `mesh` with mirror map `mirror`, and, when `ict` is given, the
/// distances from its skin vertices with y > neck_cut_y to the mesh (the
/// inner-lip list, which may be empty, is left out of the visible figures).
ControlMeshDiagnostics evaluate_control_mesh(const TriMesh& mesh, const std::vector<int>& mirror,
                                             const IctHead* ict = nullptr, double neck_cut_y = 0.0,
                                             const std::vector<int>& ict_inner_lip_vertices = {});

}  // namespace headforge::generic
