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
//   FS_FocalBlur()
//       Inside the cameras: depth of field when FS_Aperture, FS_FocalPoint and
//       FS_BlurSamples are declared before them.
//   FS_CameraVectors(Location, Direction, Right, Up, Orthographic)
//       A camera given by its vectors (written for a shifted lens): Direction to
//       the picture's centre, Right and Up spanning the picture.
//   FS_Tubes(P, R, C, Offsets, NCurves, Emissive)
//       P: array of points; R: array of radii (world units); C: array of rgb
//       colours; Offsets: array of NCurves+1 indices, curve i owns points
//       [Offsets[i], Offsets[i+1]); Emissive: true for validation (emission only),
//       false for diffuse shading. Each segment is a linear sphere_sweep whose
//       pigment interpolates the two end colours along the segment.
//   FS_Isosurface(File, BoxMin, BoxMax, Dims, Level, MaxGradient, Colour, Emissive, Specular, Shininess)
//       The surface where the trilinear value of a df3 (u in [0, 1], spanning
//       BoxMin..BoxMax as FS_TransferVolume's) equals Level; Dims: its sample
//       counts; MaxGradient: a bound on |grad u| in the df3's unit cube; Colour:
//       rgb; Emissive: true for validation; otherwise lit as the tubes with a
//       Blinn-Phong highlight Specular * (N.H)^Shininess.
//   FS_StyleLayers()
//       After a surface's texture: the tone and silhouette layers the scene
//       declares (FS_Tone, FS_Silhouette), if any.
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
//   FS_TraceVolume(FileId, FileParam, FileAlpha, FileId2, FileNx, FileNy, FileNz, FileSpeed,
//                  Appearance, Slices, ParamShift, BoxMin, BoxMax, Emission, Absorption, Samples,
//                  Cue, Light, Kd, Specular, Shininess, SilPower, SilColor, Warm, Cool,
//                  SpeedLow, SpeedHigh, ClipArray, ClipCount, EyeLocation, Orthographic, ViewDirection, Voxel)
//       A trace volume with deferred appearance (seed 003): the look is computed
//       per media sample from the grids, as scene/manifest.h (TraceVolumeDesc)
//       states. File*: df3 file names (8, 16 or 32 bits), "" for an absent grid (no FileId2:
//       w = 0.5; no normal: no depth cue; no FileSpeed: T = 1), each spanning
//       BoxMin..BoxMax like FS_TransferVolume's: trace_id, trace_param, alpha,
//       trace_id2 as they are, the normal's POV-Ray x, y, z components as
//       (n + 1) / 2, the speed divided by speed_max. Alpha is trilinear; the trace
//       tuple, normal and speed come from the nearest voxel (as the reference
//       renderer's). Voxel: the grids' voxel size (world units). Appearance: the texture PNG (RGBA, sRGB,
//       straight alpha) of Slices slices side by side, looked up at u = trace_id,
//       v = trace_param + ParamShift (repeating, up from the image's bottom),
//       slice floor(w Slices) for w = trace_id2, bilinear within the slice.
//       Emission, Absorption: coefficients per world unit at a = 1; Samples: media
//       samples per ray across the box's diagonal (it sets the step; the box is
//       cut into shells around the eye, each sampled at that step, which raises
//       max_trace_level). Cue: 0 none, 1 lighting (Kd, Specular rgb, Shininess),
//       2 silhouette (SilPower, SilColor), 3 tone (Warm, Cool); Light: unit
//       vector towards the light. SpeedLow, SpeedHigh: the speed range kept (T = 1
//       inside, 0 outside). ClipArray: array of <a, b, c, d>, the first ClipCount
//       of which are planes keeping a x + b y + c z + d >= 0. EyeLocation,
//       Orthographic, ViewDirection: the camera, for the eye vector (towards
//       EyeLocation, or -ViewDirection when Orthographic) and the shells. All
//       vectors and planes in POV-Ray's frame.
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

// Depth of field, when the scene declares FS_Aperture (POV-Ray's aperture: twice
// the lens's diameter, measured), FS_FocalPoint (on the view axis at the focus
// distance: POV-Ray focuses on the plane through it facing the camera) and
// FS_BlurSamples (lens rays per pixel, a fixed count: too few show as ghosts).
#macro FS_FocalBlur()
  #ifdef (FS_Aperture)
    aperture FS_Aperture
    blur_samples FS_BlurSamples, FS_BlurSamples
    focal_point FS_FocalPoint
  #end
#end

#macro FS_Camera(Location, LookAt, Sky, FovDeg, Aspect)
  camera {
    perspective
    location Location
    right x * Aspect
    up y
    sky Sky
    angle FovDeg
    look_at LookAt
    FS_FocalBlur()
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
    #if (!Orthographic) FS_FocalBlur() #end
  }
#end

// Emission for validation, else the shared diffuse model (docs/manifest.md):
// albedo (0.12 + 0.85 I cos), no highlight, as the reference and Blender's
// specular-free Principled BSDF (a highlight here cost the demo 12 dB).
#macro FS_TubeFinish(Emissive)
  #if (Emissive)
    finish { emission 1 ambient 0 diffuse 0 specular 0 }
  #else
    finish { emission 0 ambient 0.12 diffuse 0.85 specular 0 }
  #end
#end

// The scene's illustration style (scene/manifest.h, SurfaceStyle) as texture
// layers over a surface's own texture, when the scene declares FS_Tone and/or
// FS_Silhouette. A layer of colour c and transmit t over a lower one L gives
// (1 - t) c + t L (measured), so both formulas, linear in the lower colour, are
// exact: tone: c = T(w) / (1 - m(w)), t = m(w) over the unlit colour C, giving
// T + m C with T = w warm + (1 - w) cool and m = alpha + (beta - alpha) w; the
// silhouette: c = silhouette colour, t = s. The scene writes their color_maps over
// the `slope` (0.5 + asin(N.L) / pi) and `aoi` (1 - angle(N, E) / pi) patterns.
#macro FS_StyleLayers()
  #ifdef (FS_Tone) texture { FS_Tone } #end
  #ifdef (FS_Silhouette) texture { FS_Silhouette } #end
#end

// The position along a segment, clamped to [0, 1): one function for every
// segment (each `function` block compiles another, and POV-Ray holds at most about
// a million), its colour_map replaced per segment.
#declare FS_AlongSegment = pigment { function { min(max(z, 0), 0.999999) } }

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
          FS_AlongSegment
          color_map { [0 color C0] [1 color C1] }
          scale <1, 1, L>
          Reorient_Trans(z, Axis)
          translate P0
        }
        FS_TubeFinish(Emissive)
      }
      FS_StyleLayers()
    }
  #end
#end

#macro FS_Tubes(P, R, C, Offsets, NCurves, Emissive)
  union {
    #local I = 0;
    #while (I < NCurves)
      #local K = Offsets[I];
      #if (Offsets[I + 1] - K = 1)
        sphere { P[K], R[K] texture { pigment { color C[K] } FS_TubeFinish(Emissive) } FS_StyleLayers() }
      #end
      #while (K < Offsets[I + 1] - 1)
        FS_TubeSegment(P[K], R[K], C[K], P[K + 1], R[K + 1], C[K + 1], Emissive)
        #local K = K + 1;
      #end
      #local I = I + 1;
    #end
  }
#end

// An isosurface (scene/manifest.h, IsosurfaceDesc) over a df3 of u in [0, 1]:
// inside (POV-Ray's function < 0) where the trilinear u exceeds Level. The
// container spans the samples, first to last, and not the cell beyond the last,
// which POV-Ray blends towards the first. MaxGradient bounds |grad u| in the unit
// cube; Dims: the df3's sample counts (POV-Ray axes).
#macro FS_Isosurface(File, BoxMin, BoxMax, Dims, Level, MaxGradient, Colour, Emissive, Specular, Shininess)
  #local FS_U = function { pattern { density_file df3 File interpolate 1 } }
  isosurface {
    function { Level - FS_U(x, y, z) }
    threshold 0
    contained_by { box { <1e-6, 1e-6, 1e-6>, (Dims - <1, 1, 1>) / Dims - <1e-6, 1e-6, 1e-6> } }
    max_gradient MaxGradient
    accuracy 1e-4
    texture {
      pigment { color Colour }
      #if (Emissive)
        finish { emission 1 ambient 0 diffuse 0 specular 0 }
      #else
        finish { emission 0 ambient 0.12 diffuse 0.85 specular Specular roughness 1 / Shininess }
      #end
    }
    FS_StyleLayers()
    scale BoxMax - BoxMin
    translate BoxMin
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

// ---------------------------------------------------------------------------
// Trace volumes (seed 003). FS_TraceVolume evaluates, per media sample, the
// formula of scene/manifest.h (TraceVolumeDesc) with POV-Ray functions of t, the
// df3 unit cube's coordinates (the world point BoxMin + (BoxMax - BoxMin) t),
// taking each sample's trace tuple from its nearest voxel as the reference does.

// The product of the clip planes' tests at t, for a function body: 1 kept, 0 cut.
#macro FS_ClipTests(ClipArray, ClipCount, BoxMin, Size)
  1
  #local K = 0;
  #while (K < ClipCount)
    #local Pl = ClipArray[K];
    #local Cx = Pl.x * Size.x;
    #local Cy = Pl.y * Size.y;
    #local Cz = Pl.z * Size.z;
    #local C0 = Pl.x * BoxMin.x + Pl.y * BoxMin.y + Pl.z * BoxMin.z + Pl.t;
    * (Cx * x + Cy * y + Cz * z + C0 >= 0)
    #local K = K + 1;
  #end
#end

// The media of one trace-volume container: FS_TraceDensity0 absorbs, 1 to 3 emit
// (where FS_TraceEmits says), all functions of t, each with Samples samples.
// Samples go evenly over the interval (no adaptive extra samples: the reference
// renderer steps evenly too).
#macro FS_TraceMedium(D, Absorb, Emit, Samples, BoxMin, Size)
  media {
    method 3
    intervals 1
    samples Samples
    aa_threshold 1e9
    absorption Absorb
    emission Emit
    density {
      function { D(x, y, z) }
      color_map { [0 rgb 0] [1 rgb 1] }
      scale Size
      translate BoxMin
    }
  }
#end

#macro FS_TraceMedia(Samples, BoxMin, Size)
  FS_TraceMedium(FS_TraceDensity0, FS_TraceAbsorption, 0, Samples, BoxMin, Size)
  #if (FS_TraceEmits[0]) FS_TraceMedium(FS_TraceDensity1, 0, FS_TraceEmission[0], Samples, BoxMin, Size) #end
  #if (FS_TraceEmits[1]) FS_TraceMedium(FS_TraceDensity2, 0, FS_TraceEmission[1], Samples, BoxMin, Size) #end
  #if (FS_TraceEmits[2]) FS_TraceMedium(FS_TraceDensity3, 0, FS_TraceEmission[2], Samples, BoxMin, Size) #end
#end

// Scans the texels of the image pigment Pig (W x H texels) until it has seen one
// that is not grey and one that is not opaque: FS_ScanGrey is true where every
// texel is grey, FS_ScanOpaque where every texel's alpha is 1. Images of more
// than 2^18 texels are not scanned (parsing time): both false.
#macro FS_ScanImage(Pig, W, H)
  #local FS_Texel = function { pigment { Pig } }
  #declare FS_ScanGrey = (W * H <= 262144);
  #declare FS_ScanOpaque = FS_ScanGrey;
  #local J = 0;
  #while (J < H & (FS_ScanGrey | FS_ScanOpaque))
    #local I = 0;
    #while (I < W & (FS_ScanGrey | FS_ScanOpaque))
      #local C = FS_Texel((I + 0.5) / W, (J + 0.5) / H, 0);
      #declare FS_ScanGrey = (FS_ScanGrey & (C.red = C.green) & (C.green = C.blue));
      #declare FS_ScanOpaque = (FS_ScanOpaque & (C.transmit = 0));
      #local I = I + 1;
    #end
    #local J = J + 1;
  #end
#end

// Expressions for FS_TraceVolume's function bodies (they read its locals): the
// clip planes' tests at t;
// at the voxel's lookup position pX, pY, pZ the speed transfer as a factor and the
// texel's image x (u) and y (v); the colour channel Medium of texel pU, pV.
#macro FS_TraceClip()
  FS_ClipTests(ClipArray, ClipCount, BoxMin, Size)
#end
#macro FS_TraceKeep()
  #if (HasSpeed) * (abs(FS_Speed0(pX, pY, pZ) - SpeedMid) <= SpeedHalf) #end
#end
#macro FS_TraceU()
  ((#if (HasId2) min(max(floor(FS_W0(pX, pY, pZ) * Slices), 0), Slices - 1) #else Slice0 #end * SliceW
    + min(max(FS_Id0(pX, pY, pZ) * SliceW, 0.5), SliceW - 0.5)) / TexW)
#end
#macro FS_TraceV()
  (FS_Param0(pX, pY, pZ) + ParamShift)
#end
#macro FS_TraceChannel()
  #if (Medium = 1) FS_Tex(pU, pV, 0).red #elseif (Medium = 2) FS_Tex(pU, pV, 0).green #else FS_Tex(pU, pV, 0).blue #end
#end

// The depth cue's colour of channel Medium (Q1, Q2: the cue's colours in it), N
// from the normal grids at pX, pY, pZ and E towards the eye from x, y, z.
#macro FS_TraceNormal()
  (2 * FS_Nx0(pX, pY, pZ) - 1), (2 * FS_Ny0(pX, pY, pZ) - 1), (2 * FS_Nz0(pX, pY, pZ) - 1)
#end
#macro FS_TraceEyeLength()
  sqrt((Ex - Sx * x) * (Ex - Sx * x) + (Ey - Sy * y) * (Ey - Sy * y) + (Ez - Sz * z) * (Ez - Sz * z))
#end
#macro FS_TraceColour()
  #switch (CueUsed)
    #case (1)
      FS_Lit(FS_TraceChannel(), Q1, FS_TraceNormal(), Lx + (Ex - Sx * x) / FS_TraceEyeLength(),
             Ly + (Ey - Sy * y) / FS_TraceEyeLength(), Lz + (Ez - Sz * z) / FS_TraceEyeLength())
    #break
    #case (2)
      FS_Sil(FS_TraceChannel(), Q1, FS_TraceNormal(), Ex - Sx * x, Ey - Sy * y, Ez - Sz * z)
    #break
    #case (3)
      FS_Tone(FS_TraceChannel(), Q1, Q2, FS_TraceNormal())
    #break
    #else
      FS_TraceChannel()
  #end
#end

#macro FS_TraceVolume(FileId, FileParam, FileAlpha, FileId2, FileNx, FileNy, FileNz, FileSpeed,
    Appearance, Slices, ParamShift, BoxMin, BoxMax, Emission, Absorption, Samples,
    Cue, Light, Kd, Specular, Shininess, SilPower, SilColor, Warm, Cool,
    SpeedLow, SpeedHigh, ClipArray, ClipCount, EyeLocation, Orthographic, ViewDirection, Voxel)
  #declare FS_VolumeCount = FS_VolumeCount + 1;
  #local Size = BoxMax - BoxMin;
  #local HasId2 = (strlen(FileId2) > 0);
  #local HasSpeed = (strlen(FileSpeed) > 0);
  #local HasNormal = (strlen(FileNx) > 0 & strlen(FileNy) > 0 & strlen(FileNz) > 0);
  #local CueUsed = (HasNormal ? Cue : 0);

  // The grids. interpolate 0 takes sample floor(t n) of n: lookups at t + H (half
  // a voxel) take the nearest sample round(t n), at t + D (a voxel) the next one.
  #local FS_Id0 = function { pattern { density_file df3 FileId interpolate 0 } }
  #local FS_Param0 = function { pattern { density_file df3 FileParam interpolate 0 } }
  // One voxel in the unit cube's coordinates, per axis.
  #local Dx = 1 / floor(Size.x / Voxel + 0.5);
  #local Dy = 1 / floor(Size.y / Voxel + 0.5);
  #local Dz = 1 / floor(Size.z / Voxel + 0.5);
  #local Hx = 0.5 * Dx;
  #local Hy = 0.5 * Dy;
  #local Hz = 0.5 * Dz;
  #local FS_Alpha = function { pattern { density_file df3 FileAlpha interpolate 1 } }
  #if (HasId2)
    #local FS_W0 = function { pattern { density_file df3 FileId2 interpolate 0 } }
  #end
  #if (HasSpeed)
    // SpeedLow <= s <= SpeedHigh as one test of s.
    #local FS_Speed0 = function { pattern { density_file df3 FileSpeed interpolate 0 } }
    #local SpeedMid = 0.5 * (SpeedLow + SpeedHigh);
    #local SpeedHalf = 0.5 * (SpeedHigh - SpeedLow);
  #end
  #if (HasNormal)
    #local FS_Nx0 = function { pattern { density_file df3 FileNx interpolate 0 } }
    #local FS_Ny0 = function { pattern { density_file df3 FileNy interpolate 0 } }
    #local FS_Nz0 = function { pattern { density_file df3 FileNz interpolate 0 } }
  #end

  // The appearance: image x of slice floor(w Slices), u's texel coordinate held
  // half a texel inside the slice; image y = v, up from the bottom row (image_map
  // repeats, so v repeats and bilinear lookups wrap along it as the texture's do).
  // With assumed_gamma 1 POV-Ray decodes the PNG to linear RGB, puts texel
  // centres at (i + 1/2) / width, interpolates straight RGB and gives alpha as
  // 1 - transmit (measured).
  #local FS_TexPig = pigment { image_map { png Appearance interpolate 2 } }
  #local TexW = max_extent(FS_TexPig).x;
  #local TexH = max_extent(FS_TexPig).y;
  #local SliceW = int(TexW / Slices);
  #local Slice0 = min(max(floor(0.5 * Slices), 0), Slices - 1);  // w = 0.5 without trace_id2
  #local FS_Tex = function { pigment { FS_TexPig } }

  // The depth cues. Lx, Ly, Lz: towards the light; E (towards the eye) at the
  // sample t is <Ex - Sx tx, Ey - Sy ty, Ez - Sz tz>.
  #local Lx = Light.x;
  #local Ly = Light.y;
  #local Lz = Light.z;
  // The cosine between two vectors (0 when either is 0).
  #local FS_Cos = function(pAx, pAy, pAz, pBx, pBy, pBz) {
    (pAx * pBx + pAy * pBy + pAz * pBz)
      / max(sqrt((pAx * pAx + pAy * pAy + pAz * pAz) * (pBx * pBx + pBy * pBy + pBz * pBz)), 1e-30)
  }
  #if (Orthographic)
    #local Ex = -ViewDirection.x;
    #local Ey = -ViewDirection.y;
    #local Ez = -ViewDirection.z;
    #local Sx = 0;
    #local Sy = 0;
    #local Sz = 0;
  #else
    #local Ex = EyeLocation.x - BoxMin.x;
    #local Ey = EyeLocation.y - BoxMin.y;
    #local Ez = EyeLocation.z - BoxMin.z;
    #local Sx = Size.x;
    #local Sy = Size.y;
    #local Sz = Size.z;
  #end
  #local Spec = <Specular.red, Specular.green, Specular.blue>;
  #local Sil = <SilColor.red, SilColor.green, SilColor.blue>;
  #local WarmV = <Warm.red, Warm.green, Warm.blue>;
  #local CoolV = <Cool.red, Cool.green, Cool.blue>;
  // The cosine between N and L.
  #local FS_CosL = function(pNx, pNy, pNz) {
    (pNx * Lx + pNy * Ly + pNz * Lz) / max(sqrt(pNx * pNx + pNy * pNy + pNz * pNz), 1e-30)
  }
  // Each cue's colour from the texture's pC and the cue's colours (pS; pW, pK) in
  // one channel, N = pNx, pNy, pNz; a normal of length 0 leaves pC, as the
  // reference renderer does (16-bit normals put 0 at about 1.5e-5).
  #switch (CueUsed)
    #case (1)
      // C kd max(N.L, 0) + Cspec max(N.H, 0)^ks, H = normalize(L + E) (pHx, pHy,
      // pHz: L + E).
      #local FS_Lit = function(pC, pS, pNx, pNy, pNz, pHx, pHy, pHz) {
        select(pNx * pNx + pNy * pNy + pNz * pNz - 1e-6, pC, pC,
               pC * Kd * max(FS_CosL(pNx, pNy, pNz), 0)
                 + pS * pow(max(FS_Cos(pNx, pNy, pNz, pHx, pHy, pHz), 0), Shininess))
      }
      #local Bound = max(Kd, 0) * <1, 1, 1> + Spec;
      #local P1 = Spec;
      #local P2 = <0, 0, 0>;
    #break
    #case (2)
      // C |N.E|^p + Cs (1 - |N.E|^p) (pEx, pEy, pEz: E).
      #local FS_Sil = function(pC, pS, pNx, pNy, pNz, pEx, pEy, pEz) {
        select(pNx * pNx + pNy * pNy + pNz * pNz - 1e-6, pC, pC,
               pS + (pC - pS) * pow(abs(FS_Cos(pNx, pNy, pNz, pEx, pEy, pEz)), SilPower))
      }
      #local Bound = <max(1, Sil.x), max(1, Sil.y), max(1, Sil.z)>;
      #local P1 = Sil;
      #local P2 = <0, 0, 0>;
    #break
    #case (3)
      // Cw C max(N.L, 0) + Cc (1 - max(N.L, 0)).
      #local FS_Tone = function(pC, pW, pK, pNx, pNy, pNz) {
        select(pNx * pNx + pNy * pNy + pNz * pNz - 1e-6, pC, pC, pK + (pW * pC - pK) * max(FS_CosL(pNx, pNy, pNz), 0))
      }
      #local Bound = <max(WarmV.x, CoolV.x), max(WarmV.y, CoolV.y), max(WarmV.z, CoolV.z)>;
      #local P1 = WarmV;
      #local P2 = CoolV;
    #break
    #else
      #local Bound = <1, 1, 1>;
      #local P1 = <0, 0, 0>;
      #local P2 = <0, 0, 0>;
  #end
  // A grey texture with grey cue colours gives a grey colour: one emitting medium
  // (the red channel's density, emitting in all three) does for three. An opaque
  // texture (A = 1) needs no alpha lookups.
  FS_ScanImage(FS_TexPig, TexW, TexH)
  #local Opaque = FS_ScanOpaque;
  #local Grey = (FS_ScanGrey & (P1.x = P1.y) & (P1.y = P1.z) & (P2.x = P2.y) & (P2.y = P2.z)
                 & (Bound.x = Bound.y) & (Bound.y = Bound.z));

  // Four densities in [0, 1]: 0 absorbs a (the medium's absorption Absorption),
  // 1 to 3 emit a times a channel of the colour over that channel's bound B (the
  // medium's emission Emission B; one grey medium for a grey colour). Each is a
  // short chain of functions gated so that empty space costs one lookup:
  // trilinear alpha times the clip planes (FS_TraceDensity*); the tuple's voxel,
  // at lookup position pX, pY, pZ (FS_Pick); its speed transfer and texel pU, pV
  // (FS_Voxel); the texel's A and colour and the depth cue (FS_Texel, FS_Cued),
  // E from the sample x, y, z. Opaque textures skip A; the absorbing medium of
  // an opaque texture without a speed transfer needs alpha alone.
  #ifdef (FS_TraceDensity0) #undef FS_TraceDensity0 #end  // a previous trace volume's
  #ifdef (FS_TraceDensity1) #undef FS_TraceDensity1 #end
  #ifdef (FS_TraceDensity2) #undef FS_TraceDensity2 #end
  #ifdef (FS_TraceDensity3) #undef FS_TraceDensity3 #end
  #declare FS_TraceAbsorption = Absorption;
  #declare FS_TraceEmits = array[3] { false, false, false }
  #declare FS_TraceEmission = array[3] { <0, 0, 0>, <0, 0, 0>, <0, 0, 0> }
  #local Medium = 0;
  #while (Medium < (Grey ? 2 : 4))
    #if (Medium = 0)
      #local B = 1;
      #local Q1 = 0;
      #local Q2 = 0;
      #local Used = true;
    #else
      #local Unit = (Medium = 1 ? x : (Medium = 2 ? y : z));
      #local B = vdot(Bound, Unit);
      #local Q1 = vdot(P1, Unit);
      #local Q2 = vdot(P2, Unit);
      #local Used = (Emission * B > 0);
      #declare FS_TraceEmits[Medium - 1] = Used;
      #declare FS_TraceEmission[Medium - 1] = Emission * B * (Grey ? <1, 1, 1> : Unit);
    #end
    #if (Medium = 0 & Opaque & !HasSpeed)
      // a = alpha times the clip planes: no tuple needed.
      #declare FS_TraceDensity0 = function { min(FS_Alpha(x, y, z) * FS_TraceClip(), 1) }
    #elseif (Used)
      // FS_Voxel: pA (alpha with the clip planes) at the voxel's lookup position.
      #if (Medium = 0)
        #local FS_Voxel = function(pA, pX, pY, pZ, x, y, z) {
          min(pA FS_TraceKeep() #if (!Opaque) * (1 - FS_Tex(FS_TraceU(), FS_TraceV(), 0).transmit) #end , 1)
        }
      #elseif (CueUsed = 0 & Opaque)
        #local FS_Voxel = function(pA, pX, pY, pZ, x, y, z) {
          min(pA FS_TraceKeep() * FS_Tex(FS_TraceU(), FS_TraceV(), 0)
            #if (Medium = 1) .red #elseif (Medium = 2) .green #else .blue #end / B, 1)
        }
      #else
        // pA also with the speed transfer, at texel pU, pV.
        #if (CueUsed = 0)
          #local FS_Texel = function(pA, pU, pV, pX, pY, pZ, x, y, z) {
            select(pA, 0, 0, min(pA * (1 - FS_Tex(pU, pV, 0).transmit) * FS_TraceChannel() / B, 1))
          }
        #elseif (Opaque)
          #local FS_Texel = function(pA, pU, pV, pX, pY, pZ, x, y, z) {
            select(pA, 0, 0, min(max(pA * FS_TraceColour() / B, 0), 1))
          }
        #else
          // pAA: a (the cue skipped where it is 0).
          #local FS_Cued = function(pAA, pU, pV, pX, pY, pZ, x, y, z) {
            select(pAA, 0, 0, min(max(pAA * FS_TraceColour() / B, 0), 1))
          }
          #local FS_Texel = function(pA, pU, pV, pX, pY, pZ, x, y, z) {
            select(pA, 0, 0, FS_Cued(pA * (1 - FS_Tex(pU, pV, 0).transmit), pU, pV, pX, pY, pZ, x, y, z))
          }
          #undef FS_Cued
        #end
        #local FS_Voxel = function(pA, pX, pY, pZ, x, y, z) {
          FS_Texel(pA FS_TraceKeep(), FS_TraceU(), FS_TraceV(), pX, pY, pZ, x, y, z)
        }
        #undef FS_Texel
      #end
      // The tuple of the nearest voxel (the exporter fills a one-voxel shell around
      // each line, so a sample with coverage never reads the background's).
      #local FS_Pick = function(pA, x, y, z) { select(pA, 0, 0, FS_Voxel(pA, x + Hx, y + Hy, z + Hz, x, y, z)) }
      #switch (Medium)
        #case (0) #declare FS_TraceDensity0 = function { FS_Pick(FS_Alpha(x, y, z) * FS_TraceClip(), x, y, z) } #break
        #case (1) #declare FS_TraceDensity1 = function { FS_Pick(FS_Alpha(x, y, z) * FS_TraceClip(), x, y, z) } #break
        #case (2) #declare FS_TraceDensity2 = function { FS_Pick(FS_Alpha(x, y, z) * FS_TraceClip(), x, y, z) } #break
        #case (3) #declare FS_TraceDensity3 = function { FS_Pick(FS_Alpha(x, y, z) * FS_TraceClip(), x, y, z) } #break
      #end
      #undef FS_Pick
      #undef FS_Voxel
    #end
    #local Medium = Medium + 1;
  #end

  // The containers. POV-Ray spreads a medium's samples evenly over each interval
  // a ray spends in its container, so one box would need enough for its diagonal
  // (the exporter's Samples) on every ray. Instead the box is cut into shells
  // around the eye (slabs across the view when orthographic): a camera ray
  // crosses a shell along its thickness, which then gets the samples of that
  // thickness at the exporter's step. Neighbours leave a gap above POV-Ray's
  // intersection tolerance between them (coinciding faces drop a container), and
  // each face crossed is a trace level, so the level is raised to let rays through.
  #local Step = vlength(Size) / Samples;
  #local Corners = array[8]
  #local K = 0;
  #while (K < 8)
    #local Corners[K] = BoxMin + Size * <mod(K, 2), mod(floor(K / 2), 2), floor(K / 4)>;
    #local K = K + 1;
  #end
  #if (Orthographic)
    #local Dir = vnormalize(ViewDirection);
    #local Near = 1e30;
    #local Far = -1e30;
    #local K = 0;
    #while (K < 8)
      #local Near = min(Near, vdot(Corners[K], Dir));
      #local Far = max(Far, vdot(Corners[K], Dir));
      #local K = K + 1;
    #end
  #else
    #local Closest = <min(max(EyeLocation.x, BoxMin.x), BoxMax.x), min(max(EyeLocation.y, BoxMin.y), BoxMax.y),
                      min(max(EyeLocation.z, BoxMin.z), BoxMax.z)>;
    #local Near = vlength(Closest - EyeLocation);
    #local Far = 0;
    #local K = 0;
    #while (K < 8)
      #local Far = max(Far, vlength(Corners[K] - EyeLocation));
      #local K = K + 1;
    #end
  #end
  // Faces closer than about 1e-4 (measured, in scene units) are missed: the gap,
  // and the offsets of each trace volume's shells and box faces from another's,
  // stay above that (the box's inset, below a voxel, changes no sample); where
  // that would cut more than a sliver of a step (a scene a thousandth of this
  // scale) one container is left, sampled as the exporter says.
  #local Gap = 1.5e-4;
  #local Near = Near - 4 * Gap * FS_VolumeCount;
  #local BoxInset = 2 * Gap * FS_VolumeCount * <1, 1, 1>;
  #if (Gap < 0.05 * Step)
    #local Shells = max(1, min(64, ceil((Far - Near) / (48 * Step))));
  #else
    #local Shells = 1;
  #end
  #local Thickness = (Far - Near) / Shells;
  #local ShellSamples = (Shells > 1 ? max(2, ceil(Thickness / Step)) : Samples);
  // The trace level, never below what an earlier trace volume asked for.
  #ifndef (FS_TraceLevel) #declare FS_TraceLevel = 16; #end
  #declare FS_TraceLevel = max(FS_TraceLevel, min(256, 2 * (Shells + ClipCount) + 24));
  global_settings { max_trace_level FS_TraceLevel }
  #local K = 0;
  #while (K < Shells)
    #local R0 = Near + K * Thickness;
    #local R1 = R0 + Thickness;
    intersection {
      box { BoxMin + BoxInset, BoxMax - BoxInset }
      #if (Orthographic)
        #if (K > 0) plane { -Dir, -(R0 + Gap) } #end
        #if (K < Shells - 1) plane { Dir, R1 - Gap } #end
      #else
        #if (K > 0) sphere { EyeLocation, R0 + Gap inverse } #end
        #if (K < Shells - 1) sphere { EyeLocation, R1 - Gap } #end
      #end
      // The clip planes cut the container too (no samples where nothing is kept).
      #local J = 0;
      #while (J < ClipCount)
        #local Pl = ClipArray[J];
        #if (vlength(<Pl.x, Pl.y, Pl.z>) > 0)
          plane { -<Pl.x, Pl.y, Pl.z>, (Pl.t + Gap) / vlength(<Pl.x, Pl.y, Pl.z>) }
        #end
        #local J = J + 1;
      #end
      texture { pigment { rgbt 1 } }
      hollow
      #if (Shells > 1) no_shadow #end
      interior { FS_TraceMedia(ShellSamples, BoxMin, Size) }
    }
    #local K = K + 1;
  #end
  // Shadow rays cross the shells at any angle, often along a shell for far longer
  // than its thickness, with its few samples: thin lines then absorb by far too
  // little (measured: the floor under tornado_trace_shadow's lines came out too
  // bright). The shells cast no shadow; a box unseen by camera rays casts it
  // instead, its absorbing medium sampled by the exporter's step over the box's
  // diagonal, as the reference's shadow rays are.
  #if (Shells > 1)
    box {
      BoxMin + BoxInset, BoxMax - BoxInset
      texture { pigment { rgbt 1 } }
      hollow
      no_image
      no_reflection
      interior { FS_TraceMedium(FS_TraceDensity0, FS_TraceAbsorption, 0, Samples, BoxMin, Size) }
    }
  #end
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
