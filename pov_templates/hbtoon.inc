// hbtoon.inc: the HBToon toon shader (Unity "Custom/HBToon") for POV-Ray 3.7.
// Part of toonkit; the model is stated in toonkit's docs/hbtoon-model.md.
//
// WHAT IT GIVES YOU
//   HBToon_Texture(...)     the body of a texture { } that shades like HBToon: toon diffuse with threshold and
//                           smoothness, received shadows inside the ramp, Blinn-Phong specular
//                           (with the shader's red-channel quirk), rim light masked by the
//                           diffuse term, ambient added last.
//   HBToon_TextureFlat(...) the same for a flat part of a mesh (one normal), with an exact
//                           per-point highlight.
//   HBToon_TextureAt(...)   the same for a smooth surface seen from a camera position: N.H
//                           exact per point, no half vector (what toonkit exports).
//   HBToon_TextureAtMesh(...) the same for a mesh2 carrying toonkit's uv encoding of its
//                           normals' spread: N.H of HBToon's unnormalised interpolated normal.
//   HBToon()                the same, from named parameters (HBToon_Color etc., see below),
//                           each with the shader's default.
//   HBToon_OutlineHull(...) an inverted-hull outline for a mesh given as arrays: a transparent
//                           hull whose back faces alone show the outline colour.
//
// HOW TO CALL IT (named parameters: declare what you want to change, then call)
//   #include "hbtoon.inc"
//   #declare HBToon_LightDir = <0.45, 0.8, 0.35>;   // towards the light (a parallel light_source)
//   #declare HBToon_Half = vnormalize(HBToon_LightDir + vnormalize(CameraLocation - ObjectCentre));
//   #declare HBToon_Color = <1, 0.74, 0.46>;
//   #declare HBToon_ShadowThreshold = 0.1;
//   sphere { 0, 1 texture { HBToon() } }
//   All HBToon_* parameters are reset to their defaults after each HBToon() call.
//
// THE SCENE AROUND IT
//   - One parallel light: light_source { HBToon_LightDir * 1000 color rgb 1 parallel point_at 0 }.
//     Keep it white: the light's colour goes in HBToon_LightColor (colour × intensity).
//   - No other lights, global_settings { ambient_light 1 }, and, for the model's exact numbers
//     (Unity's Gamma colour space, no transfer function), either "#version 3.6;" with no
//     assumed_gamma (POV-Ray then turns gamma correction off, whatever File_Gamma says; this
//     is what toonkit's exported scenes do), or "#version 3.7;" with assumed_gamma 1.0 and
//     File_Gamma=1.0 on the command line.
//   - HBToon() and HBToon_Texture() take one half vector H per texture (HBToon_TextureAt
//     needs none): N.H is exact where H is right, so give each object its own texture with
//     H taken where its highlight sits.
//
// HOW IT WORKS (facts from POV-Ray's source; see toonkit's docs/renderer-notes.md)
//   slope { L } is 0.5 + asin(N.L)/pi and aoi is acos(N.D)/pi, so nested maps keyed by them
//   are lookup tables of N.L, N.V and N.H, with keys placed densely where the smoothsteps
//   turn. Patterns never see shadows; only light does. So the texture is an average of two:
//   the shadowed state A (d = 0) as ambient, and the lit increase B - A as "diffuse 1
//   brilliance 0", which a light adds only where the point is lit and N.L > 0. Both are
//   scaled by the number of averaged entries, so the average is A + s (B - A).
//
// Parameters and ranges are those of the Unity shader (out-of-range values are clamped).

#ifndef (HBToon_Inc_Temp)
#declare HBToon_Inc_Temp = version;
#version 3.6;

// --- named parameters and their defaults ------------------------------------------------
#macro HBToon__Defaults()
  #declare HBToon_Color = <1, 1, 1>;
  #declare HBToon_AmbientColor = <0.5, 0.5, 0.5>;
  #declare HBToon_EnableShadows = 1;
  #declare HBToon_ShadowThreshold = 0;
  #declare HBToon_ShadowSmoothness = 0.01;
  #declare HBToon_EnableSpecularLight = 0;
  #declare HBToon_SpecularColor = <1, 1, 1>;
  #declare HBToon_SpecularSmoothness = 0.001;
  #declare HBToon_SpecularIntensity = 32;
  #declare HBToon_EnableRimlight = 0;
  #declare HBToon_RimColor = <1, 1, 1>;
  #declare HBToon_RimSmoothness = 0.01;
  #declare HBToon_RimAmount = 0.5;
  #declare HBToon_RimIntensity = 1;
  #declare HBToon_EnableCastShadows = 1;
  #ifndef (HBToon_LightDir) #declare HBToon_LightDir = <0.321, 0.766, 0.557>; #end
  #ifndef (HBToon_LightColor) #declare HBToon_LightColor = <1, 1, 1>; #end
  #ifndef (HBToon_Half) #declare HBToon_Half = vnormalize(HBToon_LightDir + z); #end
  #declare HBToon_TableKeys = 24;  // keys across each smoothstep band
#end
HBToon__Defaults()
// Keys of the N.L and N.V tables that make the exact per-point N.H (HBToon_TextureAt).
#ifndef (HBToon_AngleKeys) #declare HBToon_AngleKeys = 256; #end
#declare HBToon__MeshUV = 0;  // set by HBToon_TextureAtMesh

// --- the model's pieces -----------------------------------------------------------------
#macro HBToon_Smoothstep(A, B, X)
  #local HBT_t = min(max((X - A) / (B - A), 0), 1);
  (HBT_t * HBT_t * (3 - 2 * HBT_t))
#end

// Specular term si for a base N.H * li (0 where the base is <= 0), only red shapes it.
#macro HBToon__Spec(Base, SpecR, Exponent, SS)
  #local HBT_p = 0;
  #if (Base > 0) #local HBT_p = pow(Base, Exponent); #end
  HBToon_Smoothstep(0.01 - SS, 0.01 + SS, SpecR * HBT_p)
#end

// slope values <-> cosines, aoi values <-> N.V
#macro HBToon__SlopeOf(C) (0.5 + asin(min(max(C, -1), 1)) / pi) #end
#macro HBToon__CosOfSlope(V) sin((V - 0.5) * pi) #end
#macro HBToon__AoiOf(NV) (acos(-min(max(NV, -1), 1)) / pi) #end
#macro HBToon__NVOfAoi(A) (-cos(A * pi)) #end
// keys of the N.H pattern: a slope value, or (N.H + 1) / 2 for the exact per-point pattern
#macro HBToon__HKey(NH, Exact) (Exact ? (min(max(NH, -1), 1) + 1) / 2 : HBToon__SlopeOf(NH)) #end
#macro HBToon__NHOfKey(K, Exact) (Exact ? 2 * K - 1 : HBToon__CosOfSlope(K)) #end

// Fills HBToon__Keys[0 .. HBToon__KeyCount-1] with sorted pattern values: the range
// [Lo, Hi] coarsely, and each band [BandLo_i, BandHi_i] (pattern values) densely.
#macro HBToon__MakeKeys(Lo, Hi, Coarse, B0Lo, B0Hi, B1Lo, B1Hi, Dense)
  #declare HBToon__Keys = array[Coarse + 2 * Dense + 8];
  #declare HBToon__KeyCount = 0;
  #local HBT_i = 0;
  #while (HBT_i <= Coarse)
    #declare HBToon__Keys[HBToon__KeyCount] = Lo + (Hi - Lo) * HBT_i / Coarse;
    #declare HBToon__KeyCount = HBToon__KeyCount + 1;
    #local HBT_i = HBT_i + 1;
  #end
  #local HBT_b = 0;
  #while (HBT_b < 2)
    #local HBT_lo = (HBT_b = 0 ? B0Lo : B1Lo);
    #local HBT_hi = (HBT_b = 0 ? B0Hi : B1Hi);
    #local HBT_lo = max(HBT_lo, Lo);
    #local HBT_hi = min(HBT_hi, Hi);
    #if (HBT_hi > HBT_lo)
      #local HBT_i = 0;
      #while (HBT_i <= Dense)
        #declare HBToon__Keys[HBToon__KeyCount] = HBT_lo + (HBT_hi - HBT_lo) * HBT_i / Dense;
        #declare HBToon__KeyCount = HBToon__KeyCount + 1;
        #local HBT_i = HBT_i + 1;
      #end
    #end
    #local HBT_b = HBT_b + 1;
  #end
  HBToon__SortKeys()
#end

// Sorts HBToon__Keys[0 .. HBToon__KeyCount-1] (insertion sort).
#macro HBToon__SortKeys()
  #local HBT_i = 1;
  #while (HBT_i < HBToon__KeyCount)
    #local HBT_v = HBToon__Keys[HBT_i];
    #local HBT_j = HBT_i - 1;
    #local HBT_go = 1;
    #while (HBT_go)
      #if (HBT_j >= 0)
        #if (HBToon__Keys[HBT_j] > HBT_v)
          #declare HBToon__Keys[HBT_j + 1] = HBToon__Keys[HBT_j];
          #local HBT_j = HBT_j - 1;
        #else
          #local HBT_go = 0;
        #end
      #else
        #local HBT_go = 0;
      #end
    #end
    #declare HBToon__Keys[HBT_j + 1] = HBT_v;
    #local HBT_i = HBT_i + 1;
  #end
#end

// |N| of HBToon's normal, interpolated from unit vertex normals and not renormalised, from
// the uv coordinates toonkit's exporter writes for a smooth mesh: each triangle has its own
// cell, corners (U, V), (U + 1/2, V), (U, V + 1/2), so the fractions give the weights w1, w2;
// U = n01 + 2^18 n12 and V = n02 hold k_ij = 1 - n_i.n_j in steps of 1e-5, and
// |N|^2 = 1 - 2 (k01 w0 w1 + k02 w0 w2 + k12 w1 w2).
#declare HBToon__NormalLength = function(x, y, z) {
  sqrt(max(1 - 2e-5 * (mod(floor(x), 262144) * (1 - 2 * (x - floor(x)) - 2 * (y - floor(y))) * 2 * (x - floor(x))
                       + floor(y) * (1 - 2 * (x - floor(x)) - 2 * (y - floor(y))) * 2 * (y - floor(y))
                       + floor(floor(x) / 262144) * 4 * (x - floor(x)) * (y - floor(y))), 0)) }

// A pigment whose grey value is (N.H + 1) / 2 at each point of a smooth surface, exactly:
// H = normalize(L + V) with V towards the camera at C, so N.H = (N.L + N.V) g where
// g = 1 / |L + V| depends on the position alone. slope { L } and aoi tables (255 intervals
// in angle: N.L and N.V to 2e-5) give G N.L + 1/2 and G N.V + 1/2 for a constant G; their
// average is (G (N.L + N.V) + 1) / 2. A pigment_map over g with entries at G = 1/2 and G = 5
// interpolates linearly in g, which is exact for a quantity linear in G. g is clamped at 5
// where |L + V| < 0.2 (the camera looking almost straight into the light).
// MeshUV 1: the mesh's uv_vectors encode its triangles as HBToon__NormalLength reads them,
// and N.H is that of HBToon's interpolated normal, not renormalised: m (N.H), m = |N|, by
// one more pigment_map, over m, exact for the same reason.
#macro HBToon__ExactNH(L, C, MeshUV)
  #local Lx_ = L.x; #local Ly_ = L.y; #local Lz_ = L.z;
  #local Cx_ = C.x; #local Cy_ = C.y; #local Cz_ = C.z;
  #local HBT_Vlen = function(x, y, z) { sqrt((Cx_ - x) * (Cx_ - x) + (Cy_ - y) * (Cy_ - y) + (Cz_ - z) * (Cz_ - z)) }
  #local HBT_G = function(x, y, z) {
    1 / sqrt(max(2 + 2 * (Lx_ * (Cx_ - x) + Ly_ * (Cy_ - y) + Lz_ * (Cz_ - z)) / HBT_Vlen(x, y, z), 0.04)) }
  #local HBT_n = min(max(floor(HBToon_AngleKeys), 2), 255);  // a map holds at most 256 entries
  function { (HBT_G(x, y, z) - 0.5) / 4.5 }
  pigment_map {
    #local HBT_k = 0;
    #while (HBT_k < 2)
      #local HBT_g = 0.5 + 4.5 * HBT_k;
      [HBT_k
      #if (MeshUV) uv_mapping function { HBToon__NormalLength(x, y, z) } pigment_map { [0 color rgb 0.5] [1 #end
      average pigment_map {
        [1 slope { L } color_map {
          #local HBT_i = 0;
          #while (HBT_i <= HBT_n)
            [HBT_i / HBT_n color rgb HBT_g * HBToon__CosOfSlope(HBT_i / HBT_n) + 0.5]
            #local HBT_i = HBT_i + 1;
          #end
        }]
        [1 aoi color_map {
          #local HBT_i = 0;
          #while (HBT_i <= HBT_n)
            #local HBT_a = 0.5 + 0.5 * HBT_i / HBT_n;
            [HBT_a color rgb HBT_g * HBToon__NVOfAoi(HBT_a) + 0.5]
            #local HBT_i = HBT_i + 1;
          #end
        }]
      }
      #if (MeshUV) ] } #end
      ]
      #local HBT_k = HBT_k + 1;
    #end
  }
#end

// Keys of the N.H pattern (Exact: (N.H + 1) / 2, else slope values): [0, 1] coarsely, and the
// highlight's edge for li = 1 and for li = Li0 densely, evenly in x = SpecR N.H^E, the
// smoothstep's argument: even in N.H, a soft edge (0.01 - SS <= 0) would get no key where
// x changes. When the edge starts at x = 0, halvings of its first step follow it down (x
// is tiny over most of N.H there, while the smoothstep still moves). Exponents E >= 1.
#macro HBToon__SpecKeys(Exact, SpecR, E, SS, Li0, Coarse, Dense)
  #local HBT_halvings = 12;
  #declare HBToon__Keys = array[Coarse + 2 * (Dense + HBT_halvings) + 4];
  #declare HBToon__KeyCount = 0;
  #local HBT_i = 0;
  #while (HBT_i <= Coarse)
    #declare HBToon__Keys[HBToon__KeyCount] = HBT_i / Coarse;
    #declare HBToon__KeyCount = HBToon__KeyCount + 1;
    #local HBT_i = HBT_i + 1;
  #end
  #local HBT_lo = max(0.01 - SS, 0);
  #local HBT_hi = min(0.01 + SS, SpecR);
  #if (HBT_hi > HBT_lo)
    #local HBT_i = 0;
    #while (HBT_i <= Dense)
      #local HBT_nh = pow((HBT_lo + (HBT_hi - HBT_lo) * HBT_i / Dense) / SpecR, 1 / E);
      #declare HBToon__Keys[HBToon__KeyCount] = HBToon__HKey(HBT_nh, Exact);
      #declare HBToon__KeyCount = HBToon__KeyCount + 1;
      #if (Li0 > 0)
        #if (HBT_nh < Li0)
          #declare HBToon__Keys[HBToon__KeyCount] = HBToon__HKey(HBT_nh / Li0, Exact);
          #declare HBToon__KeyCount = HBToon__KeyCount + 1;
        #end
      #end
      #local HBT_i = HBT_i + 1;
    #end
    #if (HBT_lo = 0)
      #local HBT_i = 1;
      #while (HBT_i <= HBT_halvings)
        #local HBT_nh = pow(HBT_hi / Dense * pow(0.5, HBT_i) / SpecR, 1 / E);
        #declare HBToon__Keys[HBToon__KeyCount] = HBToon__HKey(HBT_nh, Exact);
        #declare HBToon__KeyCount = HBToon__KeyCount + 1;
        #if (Li0 > 0)
          #if (HBT_nh < Li0)
            #declare HBToon__Keys[HBToon__KeyCount] = HBToon__HKey(HBT_nh / Li0, Exact);
            #declare HBToon__KeyCount = HBToon__KeyCount + 1;
          #end
        #end
        #local HBT_i = HBT_i + 1;
      #end
    #end
  #end
  HBToon__SortKeys()
#end

// --- the texture --------------------------------------------------------------------------
// Colours are <r, g, b> vectors in 0..1; toggles 0/1; LightDir points towards the light;
// LightColor is the light's colour × intensity; Half is the half vector for N.H.
#macro HBToon_Texture(Color, AmbientColor, EnableShadows, ShadowThreshold, ShadowSmoothness,
                      EnableSpecular, SpecularColor, SpecularSmoothness, SpecularIntensity,
                      EnableRim, RimColor, RimSmoothness, RimAmount, RimIntensity,
                      ReceiveShadows, LightDir, LightColor, Half)
  HBToon_TextureFlat(Color, AmbientColor, EnableShadows, ShadowThreshold, ShadowSmoothness,
                     EnableSpecular, SpecularColor, SpecularSmoothness, SpecularIntensity,
                     EnableRim, RimColor, RimSmoothness, RimAmount, RimIntensity,
                     ReceiveShadows, LightDir, LightColor, Half, <0, 0, 0>, <0, 0, 0>)
#end

// The same for a smooth surface seen from a camera at CameraLocation: N.H is exact per point
// (HBToon__ExactNH), so no half vector is needed and one texture serves a whole scene.
#macro HBToon_TextureAt(Color, AmbientColor, EnableShadows, ShadowThreshold, ShadowSmoothness,
                        EnableSpecular, SpecularColor, SpecularSmoothness, SpecularIntensity,
                        EnableRim, RimColor, RimSmoothness, RimAmount, RimIntensity,
                        ReceiveShadows, LightDir, LightColor, CameraLocation)
  HBToon_TextureFlat(Color, AmbientColor, EnableShadows, ShadowThreshold, ShadowSmoothness,
                     EnableSpecular, SpecularColor, SpecularSmoothness, SpecularIntensity,
                     EnableRim, RimColor, RimSmoothness, RimAmount, RimIntensity,
                     ReceiveShadows, LightDir, LightColor, <0, 0, 0>, <0, 0, 0>, CameraLocation)
#end

// The same for a mesh2 whose uv_vectors are toonkit's encoding of its normals' spread (see
// HBToon__NormalLength): N.H then uses HBToon's interpolated normal, not renormalised, as the
// shader does; on a coarse mesh that gives the highlight its facets.
#macro HBToon_TextureAtMesh(Color, AmbientColor, EnableShadows, ShadowThreshold, ShadowSmoothness,
                            EnableSpecular, SpecularColor, SpecularSmoothness, SpecularIntensity,
                            EnableRim, RimColor, RimSmoothness, RimAmount, RimIntensity,
                            ReceiveShadows, LightDir, LightColor, CameraLocation)
  #declare HBToon__MeshUV = 1;
  HBToon_TextureFlat(Color, AmbientColor, EnableShadows, ShadowThreshold, ShadowSmoothness,
                     EnableSpecular, SpecularColor, SpecularSmoothness, SpecularIntensity,
                     EnableRim, RimColor, RimSmoothness, RimAmount, RimIntensity,
                     ReceiveShadows, LightDir, LightColor, <0, 0, 0>, <0, 0, 0>, CameraLocation)
  #declare HBToon__MeshUV = 0;
#end

// The same for a flat part of a mesh whose normal is FlatNormal everywhere (a face of a
// hard-edged cube): N.H is then a function of position alone, computed per point from the
// camera at CameraLocation, so the highlight is exact. FlatNormal <0, 0, 0>: use Half, or
// with Half <0, 0, 0> too, the exact per-point N.H of a smooth surface (HBToon_TextureAt).
#macro HBToon_TextureFlat(Color, AmbientColor, EnableShadows, ShadowThreshold, ShadowSmoothness,
                      EnableSpecular, SpecularColor, SpecularSmoothness, SpecularIntensity,
                      EnableRim, RimColor, RimSmoothness, RimAmount, RimIntensity,
                      ReceiveShadows, LightDir, LightColor, Half, FlatNormal, CameraLocation)
  #local C_ = <1, 1, 1> * Color;
  #local Amb_ = <1, 1, 1> * AmbientColor;
  #local SpecC_ = <1, 1, 1> * SpecularColor;
  #local RimC_ = <1, 1, 1> * RimColor;
  #local Lc_ = <1, 1, 1> * LightColor;
  #local T_ = min(max(ShadowThreshold, -1), 1);
  #local S_ = min(max(ShadowSmoothness, 0.01), 0.5);
  #local SS_ = min(max(SpecularSmoothness, 0.001), 0.02);
  #local SI_ = min(max(SpecularIntensity, 0), 32);
  #local E_ = SI_ * SI_;
  #local RS_ = min(max(RimSmoothness, 0.01), 0.5);
  #local RA_ = min(max(RimAmount, 0), 1);
  #local RI_ = min(max(RimIntensity, 0), 1);
  #local SpecR_ = SpecC_.x;
  #local L_ = vnormalize(LightDir);
  #local Exact_ = ((vlength(FlatNormal) = 0) & (vlength(Half) = 0));
  #if (Exact_) #local H_ = L_; #else #local H_ = vnormalize(Half); #end
  #local N_ = HBToon_TableKeys;
  #local Li0_ = HBToon_Smoothstep(T_ - S_, T_ + S_, 0);  // the shadowed state: d = 0
  #if (vlength(FlatNormal) > 0)
    // slope-like value 0.5 + asin(N.H)/pi with H = normalize(L + normalize(C - P))
    #local FN_ = vnormalize(FlatNormal);
    #local Nx_ = FN_.x; #local Ny_ = FN_.y; #local Nz_ = FN_.z;
    #local Lx_ = L_.x; #local Ly_ = L_.y; #local Lz_ = L_.z;
    #local Cx_ = CameraLocation.x; #local Cy_ = CameraLocation.y; #local Cz_ = CameraLocation.z;
    #local HBT_Vlen = function(x, y, z) { sqrt((Cx_ - x) * (Cx_ - x) + (Cy_ - y) * (Cy_ - y) + (Cz_ - z) * (Cz_ - z)) }
    #local HBT_Hx = function(x, y, z) { Lx_ + (Cx_ - x) / HBT_Vlen(x, y, z) }
    #local HBT_Hy = function(x, y, z) { Ly_ + (Cy_ - y) / HBT_Vlen(x, y, z) }
    #local HBT_Hz = function(x, y, z) { Lz_ + (Cz_ - z) / HBT_Vlen(x, y, z) }
    #local HBT_NdotH = function(x, y, z) {
      (Nx_ * HBT_Hx(x, y, z) + Ny_ * HBT_Hy(x, y, z) + Nz_ * HBT_Hz(x, y, z))
      / sqrt(HBT_Hx(x, y, z) * HBT_Hx(x, y, z) + HBT_Hy(x, y, z) * HBT_Hy(x, y, z) + HBT_Hz(x, y, z) * HBT_Hz(x, y, z)) }
    #local HBT_HPattern = function(x, y, z) { 0.5 + asin(max(-1, min(1, HBT_NdotH(x, y, z)))) / pi }
    #local Flat_ = 1;
  #else
    #local Flat_ = 0;
  #end
  #if (Exact_) #local HBT_NH = pigment { HBToon__ExactNH(L_, CameraLocation, HBToon__MeshUV) } #end

  // Keys: N.L (slope of L) dense across the diffuse band; N.V (aoi) across the rim band;
  // N.H (slope of H) across the highlight's edge for li = 1 and for li = li0.
  HBToon__MakeKeys(0, 1, 4, HBToon__SlopeOf(T_ - S_), HBToon__SlopeOf(T_ + S_), 0, 0, N_)
  #local KL_ = HBToon__Keys;
  #local NKL_ = HBToon__KeyCount;
  HBToon__MakeKeys(0.5, 1, 4, HBToon__AoiOf(RA_ - RS_), HBToon__AoiOf(RA_ + RS_), 0, 0, N_)
  #local KV_ = HBToon__Keys;
  #local NKV_ = HBToon__KeyCount;
  #local HLo1_ = 0; #local HHi1_ = 0; #local HLo0_ = 0; #local HHi0_ = 0;
  #if (E_ >= 1)
    #if ((0.01 - SS_ > 0) & (SpecR_ > 0)) #local HLo1_ = pow(min((0.01 - SS_) / SpecR_, 1), 1 / E_); #end
    #if (SpecR_ > 0) #local HHi1_ = pow(min((0.01 + SS_) / SpecR_, 1), 1 / E_); #end
    #if (Li0_ > 0)
      #local HLo0_ = min(HLo1_ / Li0_, 1);
      #local HHi0_ = min(HHi1_ / Li0_, 1);
    #end
  #else
    #local HLo1_ = -0.002; #local HHi1_ = 0.002;  // pow(x, 0): a step at N.H = 0
  #end
  #if (E_ >= 1)
    HBToon__SpecKeys(Exact_, SpecR_, E_, SS_, Li0_, 16, N_)
  #else
    HBToon__MakeKeys(0, 1, 16, HBToon__HKey(HLo1_, Exact_), HBToon__HKey(HHi1_, Exact_),
                     HBToon__HKey(HLo0_, Exact_), HBToon__HKey(HHi0_, Exact_), N_)
  #end
  #local KH_ = HBToon__Keys;
  #local NKH_ = HBToon__KeyCount;

  // Vector-valued switches, as POV-Ray's ?: is for floats: On_ * X is X or 0.
  #local ShadowsOn_ = (EnableShadows != 0);
  #local RimOn_ = (EnableRim != 0);
  #local SpecOn_ = (EnableSpecular != 0);
  #local Diffuse0_ = ShadowsOn_ * C_ * Lc_ * Li0_ + (1 - ShadowsOn_) * C_;
  // A, the shadowed state: ambient + diffuse(li0) + rim(N.V) li0 + spec(N.H li0)
  #local A_Rim_ = pigment { aoi color_map {
    #local I_ = 0;
    #while (I_ < NKV_)
      #local NV_ = HBToon__NVOfAoi(KV_[I_]);
      #local G_ = HBToon_Smoothstep((1 - RA_) - RS_, (1 - RA_) + RS_, 1 - NV_) * RI_;
      [KV_[I_] color rgb Amb_ + Diffuse0_ + RimOn_ * RimC_ * G_ * Li0_]
      #local I_ = I_ + 1;
    #end
  } }
  #local A_Spec_ = pigment { #if (Flat_) function { HBT_HPattern(x, y, z) } #elseif (Exact_) pigment_pattern { HBT_NH } #else slope { H_ } #end color_map {
    #local I_ = 0;
    #while (I_ < NKH_)
      #local NH_ = HBToon__NHOfKey(KH_[I_], Exact_);
      [KH_[I_] color rgb SpecOn_ * SpecC_ * HBToon__Spec(NH_ * Li0_, SpecR_, E_, SS_)]
      #local I_ = I_ + 1;
    #end
  } }
  // D = B - A, the increase where lit: a function of N.L with N.V and of N.L with N.H
  #local D_Rim_ = pigment { slope { L_ } pigment_map {
    #local J_ = 0;
    #while (J_ < NKL_)
      #local Li_ = HBToon_Smoothstep(T_ - S_, T_ + S_, HBToon__CosOfSlope(KL_[J_]));
      [KL_[J_] aoi color_map {
        #local I_ = 0;
        #while (I_ < NKV_)
          #local NV_ = HBToon__NVOfAoi(KV_[I_]);
          #local G_ = HBToon_Smoothstep((1 - RA_) - RS_, (1 - RA_) + RS_, 1 - NV_) * RI_;
          [KV_[I_] color rgb ShadowsOn_ * C_ * Lc_ * (Li_ - Li0_) + RimOn_ * RimC_ * G_ * (Li_ - Li0_)]
          #local I_ = I_ + 1;
        #end
      }]
      #local J_ = J_ + 1;
    #end
  } }
  // (N.H outside, N.L inside: the N.H pattern, the dearer one, is evaluated once per point)
  #local D_Spec_ = pigment { #if (Flat_) function { HBT_HPattern(x, y, z) } #elseif (Exact_) pigment_pattern { HBT_NH } #else slope { H_ } #end pigment_map {
    #local I_ = 0;
    #while (I_ < NKH_)
      #local NH_ = HBToon__NHOfKey(KH_[I_], Exact_);
      [KH_[I_] slope { L_ } color_map {
        #local J_ = 0;
        #while (J_ < NKL_)
          #local Li_ = HBToon_Smoothstep(T_ - S_, T_ + S_, HBToon__CosOfSlope(KL_[J_]));
          #local Sp_ = HBToon__Spec(NH_ * Li_, SpecR_, E_, SS_) - HBToon__Spec(NH_ * Li0_, SpecR_, E_, SS_);
          [KL_[J_] color rgb SpecOn_ * SpecC_ * Sp_]
          #local J_ = J_ + 1;
        #end
      }]
      #local I_ = I_ + 1;
    #end
  } }
  #if (ReceiveShadows)
    // average of 2 textures of average-of-2 pigments: A + s (B - A) with factors 4
    average texture_map {
      [1 pigment { average pigment_map { [1 A_Rim_] [1 A_Spec_] } }
         finish { ambient 4 diffuse 0 specular 0 phong 0 reflection 0 }]
      [1 pigment { average pigment_map { [1 D_Rim_] [1 D_Spec_] } }
         finish { ambient 0 diffuse 4 brilliance 0 specular 0 phong 0 reflection 0 }]
    }
  #else
    // d = N.L everywhere: B itself, lit or not
    pigment { average pigment_map { [1 A_Rim_] [1 A_Spec_] [1 D_Rim_] [1 D_Spec_] } }
    finish { ambient 4 diffuse 0 specular 0 phong 0 reflection 0 }
  #end
#end

// The named-parameter form: uses the HBToon_* variables, then resets them to the defaults
// (HBToon_LightDir, HBToon_LightColor and HBToon_Half are kept).
#macro HBToon()
  HBToon_Texture(HBToon_Color, HBToon_AmbientColor, HBToon_EnableShadows, HBToon_ShadowThreshold,
                 HBToon_ShadowSmoothness, HBToon_EnableSpecularLight, HBToon_SpecularColor,
                 HBToon_SpecularSmoothness, HBToon_SpecularIntensity, HBToon_EnableRimlight,
                 HBToon_RimColor, HBToon_RimSmoothness, HBToon_RimAmount, HBToon_RimIntensity,
                 HBToon_EnableCastShadows, HBToon_LightDir, HBToon_LightColor, HBToon_Half)
  HBToon__Defaults()
#end

// --- the outline --------------------------------------------------------------------------
// The texture of an inverted hull: fully transparent where the ray meets the hull's outer
// side (its front faces), the outline colour where it meets the inner side (its back faces),
// which is what a front-face-culled hull drawn with a depth test shows.
#macro HBToon_OutlineTexture(OutlineColor)
  texture { pigment { rgbt <0, 0, 0, 1> } finish { ambient 0 diffuse 0 specular 0 phong 0 } }
  interior_texture { pigment { color rgb <1, 1, 1> * OutlineColor } finish { ambient 1 diffuse 0 specular 0 phong 0 } }
#end

// An object-space hull (the seed's: each vertex moved by OutlineSize along its normalised
// normal) for a mesh given as arrays of vertices, normals and <a, b, c> index triples,
// counter-clockwise seen from outside. Place it with the same transform as the mesh.
// toonkit's exporter builds hulls itself instead (world and screen widths, smooth normals,
// the depth offset) and only uses HBToon_OutlineTexture; a comment above each says which.
#macro HBToon_OutlineHull(Vertices, Normals, Faces, OutlineSize, OutlineColor)
  mesh2 {
    vertex_vectors {
      dimension_size(Vertices, 1),
      #local I_ = 0;
      #while (I_ < dimension_size(Vertices, 1))
        Vertices[I_] + OutlineSize * vnormalize(Normals[I_]),
        #local I_ = I_ + 1;
      #end
    }
    face_indices {
      dimension_size(Faces, 1),
      #local I_ = 0;
      #while (I_ < dimension_size(Faces, 1))
        // POV-Ray's triangle normal is opposite to the counter-clockwise convention, so the
        // faces are turned round: the hull's normals point out, and interior_texture shows
        // where a ray meets its back faces.
        <Faces[I_].x, Faces[I_].z, Faces[I_].y>,
        #local I_ = I_ + 1;
      #end
    }
    HBToon_OutlineTexture(OutlineColor)
    no_shadow
  }
#end

#version HBToon_Inc_Temp;
#end  // HBToon_Inc_Temp
