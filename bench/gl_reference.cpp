// The llvmpipe reference of issue 18: toonkit's three passes (a shadow-map depth pass, the
// inverted-hull outline with front faces culled, the toon pass sampling the shadow map) on
// OpenGL ES 3.0 through EGL without a window, so that Mesa's software rasterizer (llvmpipe)
// renders the same scene toonkit does. The scene is loaded with toonkit's loader and uploaded
// once; then N frames are drawn, each ended by glFinish, and the median is printed as JSON.
//
//   LIBGL_ALWAYS_SOFTWARE=1 GALLIUM_DRIVER=llvmpipe LP_NUM_THREADS=$(nproc)
//     toonkit_gl_reference SCENE.glb [--material [NAME=]FILE]... [--width 1920] [--height 1080]
//     [--shadow-map-size 2048] [--frames 10] [--png OUT.png]
//
// The shading is HBToon's formula (docs: hbtoon-model.md) in GLSL, with glPolygonOffset's
// slope-scaled depth bias instead of toonkit's: close to toonkit's frame, not the same bits;
// the timing is what this program is for.

#define EGL_EGLEXT_PROTOTYPES
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLES3/gl3.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "toonkit/image/image.h"
#include "toonkit/scene/frame.h"
#include "toonkit/scene/scene.h"
#include "toonkit/util/error.h"

using namespace toonkit;

namespace {

struct Options {
    std::string scene, png;
    std::vector<std::string> materials;
    int width = 1920, height = 1080, shadowMapSize = kDefaultShadowMapSize, frames = 10;
};

Options parseOptions(int argc, char** argv) {
    Options o;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) usageError(a + " needs a value");
            return argv[++i];
        };
        if (a == "--material")
            o.materials.push_back(value());
        else if (a == "--width")
            o.width = std::stoi(value());
        else if (a == "--height")
            o.height = std::stoi(value());
        else if (a == "--shadow-map-size")
            o.shadowMapSize = std::stoi(value());
        else if (a == "--frames")
            o.frames = std::stoi(value());
        else if (a == "--png")
            o.png = value();
        else if (o.scene.empty() && a[0] != '-')
            o.scene = a;
        else
            usageError("unknown argument '" + a + "'");
    }
    if (o.scene.empty()) usageError("usage: toonkit_gl_reference SCENE [options]");
    if (o.width < 1 || o.height < 1 || o.frames < 1 || o.shadowMapSize < 16)
        usageError("sizes and --frames must be positive");
    return o;
}

// --- EGL: a surfaceless context (everything is drawn into framebuffer objects) ------------

EGLDisplay openDisplay() {
    EGLDisplay display = EGL_NO_DISPLAY;
    auto getPlatformDisplay = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
        eglGetProcAddress("eglGetPlatformDisplayEXT"));
    if (getPlatformDisplay)
        display = getPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (display == EGL_NO_DISPLAY) display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
    if (display == EGL_NO_DISPLAY || !eglInitialize(display, nullptr, nullptr))
        throw Error("gl_reference: no EGL display (is Mesa's libegl-mesa0 installed?)");
    return display;
}

void makeContext(EGLDisplay display) {
    const EGLint configAttributes[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE,
                                       EGL_OPENGL_ES3_BIT, EGL_NONE};
    EGLConfig config;
    EGLint count = 0;
    if (!eglBindAPI(EGL_OPENGL_ES_API) ||
        !eglChooseConfig(display, configAttributes, &config, 1, &count) || count < 1)
        throw Error("gl_reference: no EGL config for OpenGL ES 3");
    const EGLint contextAttributes[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_NONE};
    EGLContext context = eglCreateContext(display, config, EGL_NO_CONTEXT, contextAttributes);
    if (context == EGL_NO_CONTEXT ||
        !eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context))
        throw Error("gl_reference: cannot make an OpenGL ES 3 context current");
}

// --- shaders -----------------------------------------------------------------------------

const char* kShadowVertex = R"(#version 300 es
layout(location = 0) in vec3 objectPosition;
uniform mat4 lightClipFromObject;
void main() { gl_Position = lightClipFromObject * vec4(objectPosition, 1.0); }
)";
const char* kShadowFragment = R"(#version 300 es
void main() {}
)";

// The seed's object-space hull: P + _OutlineSize · normalize(n), then z_clip += _DepthOffset.
const char* kOutlineVertex = R"(#version 300 es
layout(location = 0) in vec3 objectPosition;
layout(location = 1) in vec3 objectNormal;
uniform mat4 clipFromObject;
uniform float outlineSize, depthOffset;
void main() {
    gl_Position = clipFromObject * vec4(objectPosition + outlineSize * normalize(objectNormal), 1.0);
    gl_Position.z += depthOffset;
}
)";
const char* kOutlineFragment = R"(#version 300 es
precision highp float;
uniform vec4 outlineColor;
out vec4 color;
void main() { color = outlineColor; }
)";

const char* kToonVertex = R"(#version 300 es
layout(location = 0) in vec3 objectPosition;
layout(location = 1) in vec3 objectNormal;
uniform mat4 clipFromWorld, worldFromObject, lightClipFromWorld;
uniform mat3 worldNormalFromObject;
out vec3 worldPosition, worldNormal;
out vec4 lightClip;
void main() {
    vec4 world = worldFromObject * vec4(objectPosition, 1.0);
    worldPosition = world.xyz;
    worldNormal = worldNormalFromObject * objectNormal;
    lightClip = lightClipFromWorld * world;
    gl_Position = clipFromWorld * world;
}
)";
const char* kToonFragment = R"(#version 300 es
precision highp float;
precision highp sampler2DShadow;
in vec3 worldPosition, worldNormal;
in vec4 lightClip;
uniform sampler2DShadow shadowMap;
uniform vec3 towardsLight, lightRadiance, eye;
uniform vec4 baseColor, ambientColor, specularColor, rimColor;
uniform float threshold, smoothness, specularSmoothness, specularIntensity;
uniform float rimSmoothness, rimAmount, rimIntensity, depthBias;
uniform bool enableShadows, enableSpecular, enableRim, receiveShadows;
out vec4 color;
void main() {
    vec3 N = normalize(worldNormal), L = towardsLight, V = normalize(eye - worldPosition);
    vec3 shadowCoord = lightClip.xyz / lightClip.w * 0.5 + 0.5;
    float s = texture(shadowMap, vec3(shadowCoord.xy, shadowCoord.z - depthBias));
    float d = dot(N, L) * (receiveShadows ? s : 1.0);
    float li = smoothstep(threshold - smoothness, threshold + smoothness, d);
    vec3 H = normalize(L + V);
    float p = pow(max(dot(N, H) * li, 0.0), specularIntensity * specularIntensity);
    float si = smoothstep(0.01 - specularSmoothness, 0.01 + specularSmoothness, specularColor.r * p);
    float ri = smoothstep((1.0 - rimAmount) - rimSmoothness, (1.0 - rimAmount) + rimSmoothness,
                          1.0 - dot(V, N)) * li * rimIntensity;
    vec4 c = baseColor;
    if (enableShadows) c *= vec4(li * lightRadiance, 0.0);
    if (enableSpecular) c += si * specularColor;
    if (enableRim) c += ri * rimColor;
    color = clamp(c + ambientColor, 0.0, 1.0);
}
)";

GLuint compile(GLenum kind, const char* source) {
    GLuint shader = glCreateShader(kind);
    glShaderSource(shader, 1, &source, nullptr);
    glCompileShader(shader);
    GLint ok = 0;
    glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char log[2048];
        glGetShaderInfoLog(shader, sizeof log, nullptr, log);
        throw Error(std::string("gl_reference: shader does not compile: ") + log);
    }
    return shader;
}

GLuint program(const char* vertex, const char* fragment) {
    GLuint p = glCreateProgram();
    glAttachShader(p, compile(GL_VERTEX_SHADER, vertex));
    glAttachShader(p, compile(GL_FRAGMENT_SHADER, fragment));
    glLinkProgram(p);
    GLint ok = 0;
    glGetProgramiv(p, GL_LINK_STATUS, &ok);
    if (!ok) throw Error("gl_reference: program does not link");
    return p;
}

// --- the scene on the GPU ----------------------------------------------------------------

struct GpuMesh {
    GLuint vao;
    GLsizei indexCount;
    glm::mat4 worldFromObject;
    const Material* material;
};

std::vector<GpuMesh> upload(const Scene& scene, const std::vector<Material>& materials) {
    std::vector<GpuMesh> out;
    for (const MeshInstance& m : scene.meshes) {
        GpuMesh g{};
        glGenVertexArrays(1, &g.vao);
        glBindVertexArray(g.vao);
        GLuint buffers[3];
        glGenBuffers(3, buffers);
        glBindBuffer(GL_ARRAY_BUFFER, buffers[0]);
        glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(m.objectPositions.size() * sizeof(glm::vec3)),
                     m.objectPositions.data(), GL_STATIC_DRAW);
        glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
        glEnableVertexAttribArray(0);
        glBindBuffer(GL_ARRAY_BUFFER, buffers[1]);
        glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(m.objectNormals.size() * sizeof(glm::vec3)),
                     m.objectNormals.data(), GL_STATIC_DRAW);
        glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
        glEnableVertexAttribArray(1);
        glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, buffers[2]);
        glBufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(m.indices.size() * sizeof(uint32_t)),
                     m.indices.data(), GL_STATIC_DRAW);
        glBindVertexArray(0);
        g.indexCount = GLsizei(m.indices.size());
        g.worldFromObject = m.worldFromObject;
        g.material = &materials[m.materialSlot];
        out.push_back(g);
    }
    return out;
}

struct Targets {
    GLuint shadowFbo, shadowTexture, mainFbo;
};

Targets makeTargets(const Options& o) {
    Targets t{};
    glGenTextures(1, &t.shadowTexture);
    glBindTexture(GL_TEXTURE_2D, t.shadowTexture);
    glTexStorage2D(GL_TEXTURE_2D, 1, GL_DEPTH_COMPONENT24, o.shadowMapSize, o.shadowMapSize);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
    glGenFramebuffers(1, &t.shadowFbo);
    glBindFramebuffer(GL_FRAMEBUFFER, t.shadowFbo);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, t.shadowTexture, 0);

    GLuint color, depth;
    glGenRenderbuffers(1, &color);
    glBindRenderbuffer(GL_RENDERBUFFER, color);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, o.width, o.height);
    glGenRenderbuffers(1, &depth);
    glBindRenderbuffer(GL_RENDERBUFFER, depth);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, o.width, o.height);
    glGenFramebuffers(1, &t.mainFbo);
    glBindFramebuffer(GL_FRAMEBUFFER, t.mainFbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        throw Error("gl_reference: the framebuffer is incomplete");
    return t;
}

struct Programs {
    GLuint shadow, outline, toon;
};

GLint at(GLuint p, const char* name) { return glGetUniformLocation(p, name); }

void uniform(GLuint p, const char* name, const glm::mat4& m) {
    glUniformMatrix4fv(at(p, name), 1, GL_FALSE, &m[0][0]);
}
void uniform(GLuint p, const char* name, const glm::vec4& v) {
    glUniform4fv(at(p, name), 1, &v[0]);
}
void uniform(GLuint p, const char* name, const glm::vec3& v) {
    glUniform3fv(at(p, name), 1, &v[0]);
}
void uniform(GLuint p, const char* name, float v) { glUniform1f(at(p, name), v); }

// One frame: the three passes.
void drawFrame(const Options& o, const Scene& scene, const FrameSetup& f,
               const std::vector<GpuMesh>& meshes, const Targets& t, const Programs& pr) {
    // 1. Shadow map: depth only, from the light.
    glBindFramebuffer(GL_FRAMEBUFFER, t.shadowFbo);
    glViewport(0, 0, o.shadowMapSize, o.shadowMapSize);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);
    // A slope-scaled bias, as toonkit's shadow pass has, against acne at the terminator.
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(2.0f, 4.0f);
    glClear(GL_DEPTH_BUFFER_BIT);
    glUseProgram(pr.shadow);
    for (const GpuMesh& m : meshes) {
        uniform(pr.shadow, "lightClipFromObject", f.lightClipFromWorld * m.worldFromObject);
        glBindVertexArray(m.vao);
        glDrawElements(GL_TRIANGLES, m.indexCount, GL_UNSIGNED_INT, nullptr);
    }

    glDisable(GL_POLYGON_OFFSET_FILL);
    glBindFramebuffer(GL_FRAMEBUFFER, t.mainFbo);
    glViewport(0, 0, o.width, o.height);
    glClearColor(0, 0, 0, 0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glEnable(GL_CULL_FACE);
    // 2. Outline hulls, front faces culled.
    glCullFace(GL_FRONT);
    glUseProgram(pr.outline);
    for (const GpuMesh& m : meshes) {
        if (!m.material->enableOutline || m.material->outlineSize <= 0) continue;
        uniform(pr.outline, "clipFromObject", f.clipFromWorld * m.worldFromObject);
        uniform(pr.outline, "outlineSize", m.material->outlineSize);
        uniform(pr.outline, "depthOffset", m.material->depthOffset);
        uniform(pr.outline, "outlineColor", m.material->outlineColor);
        glBindVertexArray(m.vao);
        glDrawElements(GL_TRIANGLES, m.indexCount, GL_UNSIGNED_INT, nullptr);
    }
    // 3. Toon pass, sampling the shadow map.
    glCullFace(GL_BACK);
    glUseProgram(pr.toon);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, t.shadowTexture);
    glUniform1i(at(pr.toon, "shadowMap"), 0);
    uniform(pr.toon, "clipFromWorld", f.clipFromWorld);
    uniform(pr.toon, "lightClipFromWorld", f.lightClipFromWorld);
    uniform(pr.toon, "towardsLight", scene.light.towardsLight);
    uniform(pr.toon, "lightRadiance", scene.light.radiance());
    uniform(pr.toon, "eye", f.shadingEye);
    uniform(pr.toon, "depthBias", 2.0f / float(o.shadowMapSize));
    for (const GpuMesh& m : meshes) {
        const Material& mat = *m.material;
        uniform(pr.toon, "worldFromObject", m.worldFromObject);
        const glm::mat3 normalMatrix = glm::transpose(glm::inverse(glm::mat3(m.worldFromObject)));
        glUniformMatrix3fv(at(pr.toon, "worldNormalFromObject"), 1, GL_FALSE, &normalMatrix[0][0]);
        uniform(pr.toon, "baseColor", mat.color);
        uniform(pr.toon, "ambientColor", mat.ambientColor);
        uniform(pr.toon, "specularColor", mat.specularColor);
        uniform(pr.toon, "rimColor", mat.rimColor);
        uniform(pr.toon, "threshold", mat.shadowThreshold);
        uniform(pr.toon, "smoothness", mat.shadowSmoothness);
        uniform(pr.toon, "specularSmoothness", mat.specularSmoothness);
        uniform(pr.toon, "specularIntensity", mat.specularIntensity);
        uniform(pr.toon, "rimSmoothness", mat.rimSmoothness);
        uniform(pr.toon, "rimAmount", mat.rimAmount);
        uniform(pr.toon, "rimIntensity", mat.rimIntensity);
        glUniform1i(at(pr.toon, "enableShadows"), mat.enableShadows);
        glUniform1i(at(pr.toon, "enableSpecular"), mat.enableSpecular);
        glUniform1i(at(pr.toon, "enableRim"), mat.enableRim);
        glUniform1i(at(pr.toon, "receiveShadows"), mat.receiveShadows);
        glBindVertexArray(m.vao);
        glDrawElements(GL_TRIANGLES, m.indexCount, GL_UNSIGNED_INT, nullptr);
    }
    glFinish();
}

void savePng(const Options& o) {
    Image8 image(o.width, o.height);
    std::vector<uint8_t> rows(size_t(o.width) * o.height * 4);
    glReadPixels(0, 0, o.width, o.height, GL_RGBA, GL_UNSIGNED_BYTE, rows.data());
    for (int y = 0; y < o.height; ++y)  // GL's rows run bottom to top
        std::memcpy(image.at(0, y), &rows[size_t(o.height - 1 - y) * o.width * 4],
                    size_t(o.width) * 4);
    writeImage(o.png, image);
}

double msSince(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

int main(int argc, char** argv) {
    try {
        const Options o = parseOptions(argc, argv);
        Diagnostics diag;
        const Scene scene = loadGltfScene(o.scene, {}, diag);
        const std::vector<Material> materials =
            bindMaterials(scene, parseMaterialBindings(o.materials), diag);
        const FrameSetup frame = computeFrameSetup(scene, o.width, o.height, o.shadowMapSize);

        EGLDisplay display = openDisplay();
        makeContext(display);
        const Programs programs{program(kShadowVertex, kShadowFragment),
                                program(kOutlineVertex, kOutlineFragment),
                                program(kToonVertex, kToonFragment)};
        const Targets targets = makeTargets(o);
        auto tUpload = std::chrono::steady_clock::now();
        const std::vector<GpuMesh> meshes = upload(scene, materials);
        glFinish();
        const double uploadMs = msSince(tUpload);

        // The first frame compiles llvmpipe's shader variants: timed apart from the rest.
        auto tFirst = std::chrono::steady_clock::now();
        drawFrame(o, scene, frame, meshes, targets, programs);
        const double firstMs = msSince(tFirst);
        std::vector<double> frameMs;
        for (int i = 0; i < o.frames; ++i) {
            auto t = std::chrono::steady_clock::now();
            drawFrame(o, scene, frame, meshes, targets, programs);
            frameMs.push_back(msSince(t));
        }
        if (!o.png.empty()) savePng(o);
        if (glGetError() != GL_NO_ERROR) throw Error("gl_reference: an OpenGL call failed");
        std::vector<double> sorted = frameMs;
        std::sort(sorted.begin(), sorted.end());
        const char* threads = std::getenv("LP_NUM_THREADS");
        nlohmann::json j = {
            {"scene", o.scene},
            {"gl_renderer", reinterpret_cast<const char*>(glGetString(GL_RENDERER))},
            {"gl_version", reinterpret_cast<const char*>(glGetString(GL_VERSION))},
            {"lp_num_threads", threads ? threads : ""},
            {"width", o.width},
            {"height", o.height},
            {"shadow_map_size", o.shadowMapSize},
            {"triangles", scene.triangleCount()},
            {"upload_ms", uploadMs},
            {"first_frame_ms", firstMs},
            {"frames", o.frames},
            {"median_ms", sorted[sorted.size() / 2]},
            {"min_ms", sorted.front()},
            {"frame_ms", frameMs}};
        std::cout << j.dump() << std::endl;
        eglTerminate(display);
        return 0;
    } catch (const Error& e) {
        std::cerr << "toonkit_gl_reference: " << e.what() << "\n";
        return e.kind() == ErrorKind::Usage ? 2 : 1;
    } catch (const std::exception& e) {
        std::cerr << "toonkit_gl_reference: " << e.what() << "\n";
        return 2;
    }
}
