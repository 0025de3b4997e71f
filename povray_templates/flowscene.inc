// flowscene.inc — POV-Ray 3.7 macros for scenes exported by flowscene.
//
// The exporter writes scene.pov, which includes this file and calls these macros
// with data already converted to POV-Ray's frame: flowscene's world is right-handed
// with z up; POV-Ray is left-handed with y up, so a world point (x, y, z) is
// written as <x, z, y>. Swapping two axes flips handedness, so no mirror is needed
// elsewhere. All colours are linear RGB (the scene sets assumed_gamma 1.0).
//
// Macros and their inputs:
//   FS_Camera(Location, LookAt, Sky, FovDeg, Aspect)
//       Location, LookAt: points; Sky: up vector; FovDeg: full horizontal field of
//       view in degrees; Aspect: image width / height.
//   FS_OrthoCamera(Location, LookAt, Sky, Width, Aspect)
//       An orthographic camera: parallel rays from the plane through Location,
//       the picture Width world units across; Aspect: image width / height.
//   FS_CameraVectors(Location, Direction, Right, Up, Orthographic)
//       A camera given by its vectors (written for a shifted lens): Direction to
//       the picture's centre, Right and Up spanning the picture.
//   FS_Tubes(P, R, C, Offsets, NCurves, Emissive)
//       P: array of points; R: array of radii (world units); C: array of rgb
//       colours; Offsets: array of NCurves+1 indices, curve i owns points
//       [Offsets[i], Offsets[i+1]); Emissive: true for validation (emission only),
//       false for diffuse shading. Each segment is a linear sphere_sweep whose
//       pigment interpolates the two end colours along the segment.
//   FS_TransferVolume(File, BoxMin, BoxMax, AbsorptionMap, EmissionMap, Samples)
//       File: df3 file name holding u in [0, 1], the grid value normalized over the
//       data's whole extent (the color_maps place the manifest's transfer entries
//       at their u, so values interpolate before the range clamps them, as in
//       the other renderers); BoxMin, BoxMax: the box the df3 unit cube maps to
//       (sample m of n lies at BoxMin + (BoxMax-BoxMin) * m/n); AbsorptionMap:
//       color_map from u to the absorption coefficient per unit length (grey);
//       EmissionMap: color_map from u to rgb radiance per unit length (the
//       manifest's transfer table, entry for entry, so POV-Ray interpolates it as
//       the other renderers do); Samples: media samples per ray.
//   FS_ColorVolume(File, FileR, FileG, FileB, BoxMin, BoxMax, AbsorptionMap, Emission, Samples)
//       A volume whose colour varies per voxel (vector volumes): File holds u as
//       above, FileR/G/B hold A(t) times the voxel's red, green and blue; the
//       emission is Emission (rgb per unit length) times those, one medium per
//       channel; AbsorptionMap as above.
//   FS_Overlay(File, Across, Upward, Depth, BottomLeft)
//       An image over the picture (colour bars): File is a PNG (sRGB, straight
//       alpha); the unit square of the image maps to the parallelogram BottomLeft +
//       s Across + t Upward on a plane just in front of the camera, Depth gives it a
//       sliver of thickness. Drawn unlit, nearest texel, casting no shadow.
//
// Meshes (sections) need no macro: the exporter writes each as a mesh2 with a
// texture_list (one texture per colour, FS_TubeFinish), and each glyph shape once
// as a mesh2 placed per instance by `matrix` (rows: the images of the shape's x, y
// and z axes, then its origin).

#include "transforms.inc"

#macro FS_Camera(Location, LookAt, Sky, FovDeg, Aspect)
  camera {
    perspective
    location Location
    right x * Aspect
    up y
    sky Sky
    angle FovDeg
    look_at LookAt
  }
#end

// Parallel rays along the view from the plane through Location; the picture spans
// Width world units across and Width / Aspect up (the lengths of right and up).
#macro FS_OrthoCamera(Location, LookAt, Sky, Width, Aspect)
  camera {
    orthographic
    location Location
    right x * Width
    up y * Width / Aspect
    sky Sky
    look_at LookAt
  }
#end

// A camera from its own vectors (a shifted lens): rays through Location +
// Direction + u Right + v Up for u, v in [-1/2, 1/2]; Right, Up span the picture.
#macro FS_CameraVectors(Location, Direction, Right, Up, Orthographic)
  camera {
    #if (Orthographic) orthographic #else perspective #end
    location Location
    direction Direction
    right Right
    up Up
  }
#end

#macro FS_TubeFinish(Emissive)
  #if (Emissive)
    finish { emission 1 ambient 0 diffuse 0 specular 0 }
  #else
    finish { emission 0 ambient 0.12 diffuse 0.85 specular 0.15 roughness 0.02 }
  #end
#end

// One tube segment; the colour runs linearly from C0 at P0 to C1 at P1 and is held
// constant over the end caps.
#macro FS_TubeSegment(P0, R0, C0, P1, R1, C1, Emissive)
  #local Axis = P1 - P0;
  #local L = vlength(Axis);
  #if (L > 1e-12)
    sphere_sweep {
      linear_spline 2, P0, R0, P1, R1
      texture {
        pigment {
          function { min(max(z, 0), 0.999999) }
          color_map { [0 color C0] [1 color C1] }
          scale <1, 1, L>
          Reorient_Trans(z, Axis)
          translate P0
        }
        FS_TubeFinish(Emissive)
      }
    }
  #end
#end

#macro FS_Tubes(P, R, C, Offsets, NCurves, Emissive)
  union {
    #local I = 0;
    #while (I < NCurves)
      #local K = Offsets[I];
      #if (Offsets[I + 1] - K = 1)
        sphere { P[K], R[K] texture { pigment { color C[K] } FS_TubeFinish(Emissive) } }
      #end
      #while (K < Offsets[I + 1] - 1)
        FS_TubeSegment(P[K], R[K], C[K], P[K + 1], R[K + 1], C[K + 1], Emissive)
        #local K = K + 1;
      #end
      #local I = I + 1;
    #end
  }
#end

// Media containers whose faces coincide (two volumes over the same domain) make
// POV-Ray count the shared face twice or not at all; each container is inset by a
// little more than the one before. The df3 files pad the data with a background
// voxel on every side, so an inset below one voxel changes no sample.
#declare FS_VolumeCount = 0;

#macro FS_TransferVolume(File, BoxMin, BoxMax, AbsorptionMap, EmissionMap, Samples)
  #declare FS_VolumeCount = FS_VolumeCount + 1;
  #local Inset = 1e-5 * FS_VolumeCount;
  box {
    <Inset, Inset, Inset>, <1 - Inset, 1 - Inset, 1 - Inset>
    texture { pigment { rgbt 1 } }
    hollow
    interior {
      // Two media over the same density: their coefficients add, so one absorbs
      // by A(t) and the other emits E(t), as the transfer table says.
      media {
        method 3
        intervals 1
        samples Samples
        absorption 1
        density {
          density_file df3 File interpolate 1
          color_map { AbsorptionMap }
        }
      }
      media {
        method 3
        intervals 1
        samples Samples
        emission 1
        density {
          density_file df3 File interpolate 1
          color_map { EmissionMap }
        }
      }
    }
    scale BoxMax - BoxMin
    translate BoxMin
  }
#end

#macro FS_ChannelMedium(File, Emission, Samples)
  media {
    method 3
    intervals 1
    samples Samples
    emission Emission
    density {
      density_file df3 File interpolate 1
      color_map { [0 rgb 0] [1 rgb 1] }
    }
  }
#end

#macro FS_ColorVolume(File, FileR, FileG, FileB, BoxMin, BoxMax, AbsorptionMap, Emission, Samples)
  #declare FS_VolumeCount = FS_VolumeCount + 1;
  #local Inset = 1e-5 * FS_VolumeCount;
  box {
    <Inset, Inset, Inset>, <1 - Inset, 1 - Inset, 1 - Inset>
    texture { pigment { rgbt 1 } }
    hollow
    interior {
      media {
        method 3
        intervals 1
        samples Samples
        absorption 1
        density {
          density_file df3 File interpolate 1
          color_map { AbsorptionMap }
        }
      }
      FS_ChannelMedium(FileR, Emission * <1, 0, 0>, Samples)
      FS_ChannelMedium(FileG, Emission * <0, 1, 0>, Samples)
      FS_ChannelMedium(FileB, Emission * <0, 0, 1>, Samples)
    }
    scale BoxMax - BoxMin
    translate BoxMin
  }
#end

// An image over the picture: a unit square textured with the PNG (sRGB, straight
// alpha, nearest texel) mapped by Across, Upward, Depth (vectors) onto the plane
// just in front of the camera, corner BottomLeft; unlit, casting no shadow.
#macro FS_Overlay(File, Across, Upward, Depth, BottomLeft)
  box {
    <0, 0, 0>, <1, 1, 1>
    texture {
      pigment { image_map { png File once } }
      finish { emission 1 ambient 0 diffuse 0 specular 0 }
    }
    no_shadow
    matrix <Across.x, Across.y, Across.z, Upward.x, Upward.y, Upward.z, Depth.x, Depth.y, Depth.z,
            BottomLeft.x, BottomLeft.y, BottomLeft.z>
  }
#end
