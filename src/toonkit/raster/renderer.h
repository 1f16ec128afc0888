#pragma once
// A frame of the HBToon model: shadow map from the directional light, then the main pass:
// the toon pass, each band of rows shaded as soon as it is drawn, once per pixel an object
// shows, with the batched form of shadeHBToon(); then the inverted-hull outlines, drawn over
// it, which paint their colour on the pixels they win.

#include <memory>
#include <optional>
#include <vector>

#include "toonkit/image/image.h"
#include "toonkit/material/material.h"
#include "toonkit/model/hbtoon.h"
#include "toonkit/raster/rasterizer.h"
#include "toonkit/scene/frame.h"
#include "toonkit/scene/scene.h"

namespace toonkit {

struct RenderOptions {
    int width = 640, height = 480;
    int samples = 1;                      // per pixel: 1, 4, 9 or 16 (an n×n grid, box-filtered)
    std::optional<glm::vec3> background;  // none: black with alpha 0
    int shadowMapSize = kDefaultShadowMapSize;
    bool shadows = true;   // off: s = 1 everywhere and no shadow pass (benchmarks)
    bool outlines = true;  // off: no outline pass (benchmarks)
    // Off: every pixel of a long run proven uniformly lit is shaded all the same, rather than
    // given its state's colour (tests and A/Bs; the image is the same).
    bool uniformRuns = true;
    // When set (and samples == 1): per pixel, which material and which toon band it shows,
    // as pixelLabel() encodes it. For the validation report's per-region colour differences.
    std::vector<uint32_t>* labels = nullptr;
};

// 0 is the background; otherwise (material slot + 1) × 8 + band.
inline uint32_t pixelLabel(int slot, ToonBand band) {
    return (static_cast<uint32_t>(slot) + 1) * 8 + static_cast<uint32_t>(band);
}
// pixelLabel()'s parts: the material slot (-1 for the background) and the band.
inline int labelSlot(uint32_t label) { return static_cast<int>(label / 8) - 1; }
inline ToonBand labelBand(uint32_t label) { return static_cast<ToonBand>(label % 8); }

// Limits on what one render may ask for, named in messages.
constexpr int kMaxImageSide = 16384;
constexpr int64_t kMaxRenderPixels = int64_t(1)
                                     << 27;  // after supersampling: 128 Mpixel, ~1.5 GiB of buffers

struct RenderStats {
    // Wall times of the stages; the main pass rasterizes the outline hulls and the toon
    // pass and shades each band of rows as soon as it is drawn. shadeCpuMs is the part of
    // it spent shading, summed over the threads. vertexMs is the images' decoding and, in a
    // frame that decodes, the textured meshes' vertices; the main pass's projection computes
    // the others'.
    double vertexMs = 0, shadowMs = 0, mainMs = 0, resolveMs = 0;
    // Within vertexMs, on one of its threads while the others transform vertices, getting
    // the textures: decoding those no earlier frame of this renderer decoded (Renderer keeps
    // them while frames ask for them).
    double textureMs = 0;
    double shadeCpuMs = 0;
    double renderMs() const { return vertexMs + shadowMs + mainMs + resolveMs; }
    RasterStats shadowPass, mainPass;
    uint64_t shadedPixels = 0;  // by HBToon (an outline may cover a few of them afterwards)
    // Of those that receive shadows, the pixels proven lit without a shadow-map lookup: their
    // batch faces the light and looks only at texels no caster reached (DepthTarget::holdsOne).
    uint64_t provenLitPixels = 0;
    // Of those shaded, the pixels of long runs given their material's one lit colour unshaded:
    // untextured, without specular or rim, proven fully lit (li = 1) and, where it receives
    // shadows, proven lit as above.
    uint64_t uniformPixels = 0;
};

// Perspective-correct barycentrics of the point at `ndc` in the triangle given by its clip
// positions, straight from clip space (2D homogeneous rasterization, Olano & Greer 1997):
// valid for triangles that cross the near plane too.
glm::vec3 perspectiveBarycentrics(const glm::vec4& c0, const glm::vec4& c1, const glm::vec4& c2,
                                  glm::vec2 ndc);

// The shadow pass of a frame: every mesh into a size × size depth map from the light.
RasterStats drawShadowMap(const Scene& scene, const FrameSetup& frame, int size, Rasterizer& raster,
                          DepthTarget& shadowMap);

// Checks the options (sizes, samples) and throws a usage error naming the option.
void validateRenderOptions(const RenderOptions& options);

class Renderer {
  public:
    explicit Renderer(ThreadPool& pool);
    ~Renderer();
    // `materials` has one entry per scene material slot.
    Image render(const Scene& scene, const std::vector<Material>& materials,
                 const RenderOptions& options, RenderStats* stats = nullptr);
    // The same image as quantize8() of render()'s, pixel for pixel, written as 8 bits
    // directly (a quarter of the memory: what a PNG needs).
    Image8 render8(const Scene& scene, const std::vector<Material>& materials,
                   const RenderOptions& options, RenderStats* stats = nullptr);

    // Allocates the largest buffers a frame of this scene and these options needs (the shadow
    // map, the shaded vertices, the frame the outline hulls are drawn over, the image: 8-bit
    // for render8(), else float) without touching them; the next frame uses them. A process
    // that has just loaded a scene calls it before returnFreedMemory() (util/memory.h), so
    // that they take the pages loading freed instead of fresh ones, which cost the first frame
    // ~0.1 ms per MB to fault in (ten times that on a host short of memory).
    void reserve(const Scene& scene, const std::vector<Material>& materials,
                 const RenderOptions& options, bool eightBit);

  private:
    void renderInto(const Scene& scene, const std::vector<Material>& materials,
                    const RenderOptions& options, RenderStats* stats, Image* floatOut,
                    Image8* byteOut);

    ThreadPool& pool_;
    Rasterizer raster_;
    // The per-frame buffers a process that renders several frames (validate, a benchmark)
    // keeps instead of faulting in fresh pages each time: the shadow map and the shaded
    // vertices (34 MB for the headline scene).
    struct FrameBuffers;
    std::unique_ptr<FrameBuffers> buffers_;
};

}  // namespace toonkit
