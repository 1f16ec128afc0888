// A hand-written POV-Ray scene that uses hbtoon.inc on its own: the documented usage.
#version 3.6;
global_settings { ambient_light 1 max_trace_level 20 }
#include "hbtoon.inc"
camera { location <3.2, 2.6, 4.2> look_at <0, 0.8, 0> right x*4/3 }
#declare L = vnormalize(<0.45, 0.8, 0.35>);
light_source { L * 1000 color rgb 1 parallel point_at 0 }
#declare HBToon_LightDir = L;
#declare HBToon_Half = vnormalize(L + vnormalize(<3.2, 2.6, 4.2> - <0, 1, 0>));
#declare HBToon_Color = <1, 0.74, 0.46>;
#declare HBToon_AmbientColor = <0.35, 0.13, 0.22>;
#declare HBToon_ShadowThreshold = 0.1;
#declare HBToon_EnableSpecularLight = 1;
#declare HBToon_SpecularColor = <0.575, 0.526, 0.492>;
#declare HBToon_SpecularIntensity = 18.2;
#declare HBToon_EnableRimlight = 1;
#declare HBToon_RimAmount = 0.3;
#declare HBToon_RimIntensity = 0.6;
sphere { <0, 1.05, 0>, 1 texture { HBToon() } }
#declare HBToon_Color = <0.45, 0.65, 0.4>;
#declare HBToon_AmbientColor = <0.12, 0.16, 0.2>;
#declare HBToon_ShadowSmoothness = 0.02;
plane { y, 0 texture { HBToon() } }
// An outline from the include's own hull macro, on a small mesh given as arrays.
#declare V = array[4] { <-2.5, 0.2, 1>, <-1.5, 0.2, 1>, <-2, 1.2, 1>, <-2, 0.5, 1.8> };
#declare Nrm = array[4] { <-1, -0.3, -0.5>, <1, -0.3, -0.5>, <0, 1, 0>, <0, 0, 1> };
#declare F = array[4] { <0, 2, 1>, <0, 1, 3>, <1, 2, 3>, <0, 3, 2> };
mesh2 { vertex_vectors { 4, V[0], V[1], V[2], V[3] } face_indices { 4, F[0], F[1], F[2], F[3] }
        texture { HBToon() } }
HBToon_OutlineHull(V, Nrm, F, 0.05, <0, 0, 0>)
