#include "toonkit/scene/accessor.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "toonkit/util/error.h"

namespace toonkit {

namespace {

std::string typeName(int type) {
    switch (type) {
        case TINYGLTF_TYPE_SCALAR:
            return "SCALAR";
        case TINYGLTF_TYPE_VEC2:
            return "VEC2";
        case TINYGLTF_TYPE_VEC3:
            return "VEC3";
        case TINYGLTF_TYPE_VEC4:
            return "VEC4";
        case TINYGLTF_TYPE_MAT2:
            return "MAT2";
        case TINYGLTF_TYPE_MAT3:
            return "MAT3";
        case TINYGLTF_TYPE_MAT4:
            return "MAT4";
        default:
            return "type " + std::to_string(type);
    }
}

std::string componentName(int ct) {
    switch (ct) {
        case TINYGLTF_COMPONENT_TYPE_BYTE:
            return "BYTE (5120)";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
            return "UNSIGNED_BYTE (5121)";
        case TINYGLTF_COMPONENT_TYPE_SHORT:
            return "SHORT (5122)";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
            return "UNSIGNED_SHORT (5123)";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
            return "UNSIGNED_INT (5125)";
        case TINYGLTF_COMPONENT_TYPE_FLOAT:
            return "FLOAT (5126)";
        default:
            return std::to_string(ct);
    }
}

double readComponent(const unsigned char* p, int ct) {
    switch (ct) {
        case TINYGLTF_COMPONENT_TYPE_BYTE: {
            int8_t v;
            std::memcpy(&v, p, 1);
            return v;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
            return *p;
        case TINYGLTF_COMPONENT_TYPE_SHORT: {
            int16_t v;
            std::memcpy(&v, p, 2);
            return v;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
            uint16_t v;
            std::memcpy(&v, p, 2);
            return v;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
            uint32_t v;
            std::memcpy(&v, p, 4);
            return v;
        }
        default: {
            float v;
            std::memcpy(&v, p, 4);
            return v;
        }
    }
}

// The glTF spec's decoding of normalized integers.
float normalizedValue(double c, int ct) {
    switch (ct) {
        case TINYGLTF_COMPONENT_TYPE_BYTE:
            return std::max(float(c) / 127.0f, -1.0f);
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
            return float(c) / 255.0f;
        case TINYGLTF_COMPONENT_TYPE_SHORT:
            return std::max(float(c) / 32767.0f, -1.0f);
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
            return float(c) / 65535.0f;
        default:
            return float(c);
    }
}

// Columns of MAT2 (1-byte components) and MAT3 (1- and 2-byte components) start on 4-byte
// boundaries: the byte offset of component k of one element.
size_t componentOffset(int type, int ct, int k) {
    const size_t size = static_cast<size_t>(tinygltf::GetComponentSizeInBytes(ct));
    int rows = type == TINYGLTF_TYPE_MAT2 ? 2 : type == TINYGLTF_TYPE_MAT3 ? 3 : 0;
    if (rows && rows * size % 4) {
        const size_t columnBytes = (rows * size + 3) / 4 * 4;
        return (k / rows) * columnBytes + (k % rows) * size;
    }
    return k * size;
}

size_t elementSize(int type, int ct) {
    const int n = tinygltf::GetNumComponentsInType(type);
    return componentOffset(type, ct, n - 1) +
           static_cast<size_t>(tinygltf::GetComponentSizeInBytes(ct));
}

}  // namespace

const tinygltf::Accessor& AccessorReader::accessor(int index, const std::string& what) const {
    if (index < 0 || index >= static_cast<int>(model_.accessors.size()))
        fail(path_,
             what + " refers to accessor " + std::to_string(index) + ", which does not exist");
    return model_.accessors[index];
}

size_t AccessorReader::count(int index, const std::string& what) const {
    return accessor(index, what).count;
}

const unsigned char* AccessorReader::viewData(int bufferView, size_t byteOffset, size_t elemSize,
                                              size_t count, size_t stride,
                                              const std::string& name) const {
    if (bufferView < 0 || bufferView >= static_cast<int>(model_.bufferViews.size()))
        fail(path_, name + " has no valid bufferView");
    const auto& view = model_.bufferViews[bufferView];
    if (view.buffer < 0 || view.buffer >= static_cast<int>(model_.buffers.size()))
        fail(path_, name + ": bufferView " + std::to_string(bufferView) + " has no valid buffer");
    const auto& buffer = model_.buffers[view.buffer];
    if (view.byteOffset > buffer.data.size() ||
        view.byteLength > buffer.data.size() - view.byteOffset)
        fail(path_, name + ": bufferView " + std::to_string(bufferView) +
                        " reaches past the end of buffer " + std::to_string(view.buffer) + " (" +
                        std::to_string(buffer.data.size()) + " bytes)");
    if (count == 0) return nullptr;
    // In 64 bits a count × stride that overflows is caught by the division.
    if (stride && (count - 1) > (view.byteLength / stride + 1))
        fail(path_, name + " reaches past the end of its bufferView (" + std::to_string(count) +
                        " elements)");
    const size_t end = byteOffset + stride * (count - 1) + elemSize;
    if (byteOffset > view.byteLength || end > view.byteLength)
        fail(path_, name + " reaches past the end of its bufferView (" + std::to_string(end) +
                        " > " + std::to_string(view.byteLength) + " bytes)");
    return buffer.data.data() + view.byteOffset + byteOffset;
}

std::vector<double> AccessorReader::readRaw(int index, int type,
                                            std::initializer_list<int> componentTypes,
                                            const std::string& what, int& ct,
                                            bool& normalized) const {
    const auto& acc = accessor(index, what);
    const std::string name = what + " (accessor " + std::to_string(index) + ")";
    if (acc.type != type)
        fail(path_, name + " is " + typeName(acc.type) + "; the spec asks for " + typeName(type));
    ct = acc.componentType;
    bool okType = false;
    for (int c : componentTypes) okType |= ct == c;
    if (!okType) {
        std::string allowed;
        for (int c : componentTypes) allowed += (allowed.empty() ? "" : ", ") + componentName(c);
        fail(path_,
             name + " has component type " + componentName(ct) + "; the spec allows " + allowed);
    }
    normalized = acc.normalized;
    if (normalized &&
        (ct == TINYGLTF_COMPONENT_TYPE_FLOAT || ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
        fail(path_, name + " is normalized with component type " + componentName(ct) +
                        ", which the spec forbids");
    const int n = tinygltf::GetNumComponentsInType(type);
    const size_t count = acc.count;
    const size_t elemSize = elementSize(type, ct);
    const unsigned char* p = nullptr;
    size_t stride = elemSize;
    if (acc.bufferView >= 0) {
        // The data bounds the count (checked before anything is allocated).
        const auto* view = acc.bufferView < static_cast<int>(model_.bufferViews.size())
                               ? &model_.bufferViews[acc.bufferView]
                               : nullptr;
        stride = view && view->byteStride ? view->byteStride : elemSize;
        if (stride < elemSize)
            fail(path_,
                 name + ": byteStride " + std::to_string(stride) + " is smaller than an element");
        p = viewData(acc.bufferView, acc.byteOffset, elemSize, count, stride, name);
    } else {
        // All zeros but for sparse values: nothing in the file bounds the count.
        constexpr size_t kMaxZeroElements = size_t(1) << 24;
        if (count > kMaxZeroElements)
            fail(path_, name + " has no bufferView and " + std::to_string(count) +
                            " elements, more than toonkit reads (" +
                            std::to_string(kMaxZeroElements) + ")");
    }
    std::vector<double> out(count * n, 0.0);
    if (p) {
        for (size_t i = 0; i < count; ++i)
            for (int k = 0; k < n; ++k)
                out[i * n + k] = readComponent(p + i * stride + componentOffset(type, ct, k), ct);
    }
    if (acc.sparse.isSparse) {
        const auto& sp = acc.sparse;
        const std::string sname = name + " sparse";
        if (sp.count < 1 || static_cast<size_t>(sp.count) > count)
            fail(path_, sname + " count " + std::to_string(sp.count) +
                            " is not between 1 and the accessor's " + std::to_string(count));
        const int ict = sp.indices.componentType;
        if (ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
            ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
            ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
            fail(path_, sname + " indices have component type " + componentName(ict) +
                            "; the spec allows UNSIGNED_BYTE, UNSIGNED_SHORT, UNSIGNED_INT");
        const size_t isz = static_cast<size_t>(tinygltf::GetComponentSizeInBytes(ict));
        if (sp.indices.byteOffset < 0 || sp.values.byteOffset < 0)
            fail(path_, sname + " has a negative byteOffset");
        const unsigned char* ip =
            viewData(sp.indices.bufferView, static_cast<size_t>(sp.indices.byteOffset), isz,
                     sp.count, isz, sname + " indices");
        const unsigned char* vp =
            viewData(sp.values.bufferView, static_cast<size_t>(sp.values.byteOffset), elemSize,
                     sp.count, elemSize, sname + " values");
        double previous = -1;
        for (int s = 0; s < sp.count; ++s) {
            const double target = readComponent(ip + s * isz, ict);
            if (!(target < static_cast<double>(count)))
                fail(path_, sname + " index " + std::to_string(s) + " is " +
                                std::to_string(uint64_t(target)) + ", past the accessor's " +
                                std::to_string(count) + " elements");
            if (!(target > previous))
                fail(path_, sname + " indices are not strictly increasing (index " +
                                std::to_string(s) + ")");
            previous = target;
            const size_t t = static_cast<size_t>(target);
            for (int k = 0; k < n; ++k)
                out[t * n + k] =
                    readComponent(vp + s * elemSize + componentOffset(type, ct, k), ct);
        }
    }
    return out;
}

// Plain tightly packed or strided data of one component type, no sparse: copied directly
// (what nearly every float attribute and index buffer is; a 1M-triangle mesh loads at the
// speed it did before accessors of every kind were read).
template <class T>
bool AccessorReader::readPlain(int index, int type, std::initializer_list<int> componentTypes,
                               const std::string& what, int plainType, std::vector<T>& out) const {
    const auto& acc = accessor(index, what);
    if (acc.sparse.isSparse || acc.bufferView < 0 || acc.componentType != plainType ||
        acc.type != type || acc.normalized)
        return false;
    bool allowed = false;
    for (int c : componentTypes) allowed |= c == plainType;
    if (!allowed) return false;
    const int n = tinygltf::GetNumComponentsInType(type);
    const size_t elemSize = sizeof(T) * n;
    const auto* view = acc.bufferView < static_cast<int>(model_.bufferViews.size())
                           ? &model_.bufferViews[acc.bufferView]
                           : nullptr;
    const size_t stride = view && view->byteStride ? view->byteStride : elemSize;
    if (stride < elemSize) return false;  // readRaw says why
    const std::string name = what + " (accessor " + std::to_string(index) + ")";
    const unsigned char* p =
        viewData(acc.bufferView, acc.byteOffset, elemSize, acc.count, stride, name);
    out.resize(acc.count * n);
    if (stride == elemSize) {
        if (acc.count) std::memcpy(out.data(), p, acc.count * elemSize);
    } else {
        for (size_t i = 0; i < acc.count; ++i)
            std::memcpy(out.data() + i * n, p + i * stride, elemSize);
    }
    return true;
}

std::vector<float> AccessorReader::readFloats(int index, int type,
                                              std::initializer_list<int> componentTypes,
                                              const std::string& what) const {
    std::vector<float> plain;
    if (readPlain(index, type, componentTypes, what, TINYGLTF_COMPONENT_TYPE_FLOAT, plain)) {
        // x - x is 0 exactly when x is finite: a test that vectorizes, then the search for
        // the element to name only when one is not.
        bool finite = true;
        for (const float x : plain) finite &= (x - x) == 0.0f;
        if (!finite)
            for (size_t i = 0; i < plain.size(); ++i)
                if (!std::isfinite(plain[i]))
                    fail(path_, what + " (accessor " + std::to_string(index) + ") element " +
                                    std::to_string(i / tinygltf::GetNumComponentsInType(type)) +
                                    " is not finite");
        return plain;
    }
    int ct;
    bool normalized;
    std::vector<double> raw = readRaw(index, type, componentTypes, what, ct, normalized);
    std::vector<float> out(raw.size());
    for (size_t i = 0; i < raw.size(); ++i) {
        out[i] = normalized ? normalizedValue(raw[i], ct) : static_cast<float>(raw[i]);
        if (!std::isfinite(out[i]))
            fail(path_, what + " (accessor " + std::to_string(index) + ") element " +
                            std::to_string(i / tinygltf::GetNumComponentsInType(type)) +
                            " is not finite");
    }
    return out;
}

std::vector<uint32_t> AccessorReader::readUints(int index, int type,
                                                std::initializer_list<int> componentTypes,
                                                const std::string& what) const {
    std::vector<uint32_t> plain;
    if (readPlain(index, type, componentTypes, what, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, plain))
        return plain;
    std::vector<uint16_t> shorts;
    if (readPlain(index, type, componentTypes, what, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                  shorts))
        return std::vector<uint32_t>(shorts.begin(), shorts.end());
    std::vector<uint8_t> bytes;
    if (readPlain(index, type, componentTypes, what, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, bytes))
        return std::vector<uint32_t>(bytes.begin(), bytes.end());
    int ct;
    bool normalized;
    std::vector<double> raw = readRaw(index, type, componentTypes, what, ct, normalized);
    if (normalized)
        fail(path_, what + " (accessor " + std::to_string(index) +
                        ") is normalized; it must hold integers");
    std::vector<uint32_t> out(raw.size());
    for (size_t i = 0; i < raw.size(); ++i) out[i] = static_cast<uint32_t>(raw[i]);
    return out;
}

void checkRequiredExtensions(const tinygltf::Model& model, const std::string& path) {
    checkRequiredExtensions(model.extensionsRequired, path);
}

void checkRequiredExtensions(const std::vector<std::string>& required, const std::string& path) {
    static const char* kImplemented[] = {
        "KHR_lights_punctual",
        "KHR_mesh_quantization",
        "KHR_texture_transform",
#if defined(TOONKIT_HAVE_DRACO)
        "KHR_draco_mesh_compression",
#endif
#if defined(TOONKIT_HAVE_MESHOPT)
        "EXT_meshopt_compression",
#endif
    };
    for (const auto& ext : required) {
        bool known = false;
        for (const char* k : kImplemented) known |= ext == k;
        if (!known) {
            std::string list;
            for (const char* k : kImplemented) list += (list.empty() ? "" : ", ") + std::string(k);
            fail(path, "the file requires the extension " + ext +
                           ", which toonkit does not implement (it implements " + list + ")");
        }
    }
}

}  // namespace toonkit
