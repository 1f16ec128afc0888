#pragma once
// Reading glTF accessors whatever their encoding: every component type, normalized
// integers (KHR_mesh_quantization), strided views, sparse substitution, accessors with no
// bufferView (zeros). Every check names the file and the accessor. Also the list of
// extensions toonkit implements, which `extensionsRequired` is checked against.

// gltf_loader.cpp includes tiny_gltf.h first, with its implementation; a second inclusion
// there would repeat the implementation part, which its include guard does not cover.
#ifndef TINY_GLTF_H_
#include <tiny_gltf.h>
#endif

#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

namespace toonkit {

class AccessorReader {
  public:
    AccessorReader(const tinygltf::Model& model, const std::string& path)
        : model_(model), path_(path) {}

    // The accessor as floats, `components` per element (count × components values), with
    // normalized integers mapped as the glTF spec says (max(c / (2^(n-1) - 1), -1) for signed
    // types, c / (2^n - 1) for unsigned) and other integers taken as their values. `type` is
    // the TINYGLTF_TYPE_ the attribute must have; `componentTypes` the ones the spec allows.
    std::vector<float> readFloats(int index, int type, std::initializer_list<int> componentTypes,
                                  const std::string& what) const;
    // Integer data (indices, joints), exactly.
    std::vector<uint32_t> readUints(int index, int type, std::initializer_list<int> componentTypes,
                                    const std::string& what) const;
    size_t count(int index, const std::string& what) const;
    const std::string& path() const { return path_; }

  private:
    const tinygltf::Accessor& accessor(int index, const std::string& what) const;
    // Raw component values as double, before normalization, sparse applied.
    std::vector<double> readRaw(int index, int type, std::initializer_list<int> componentTypes,
                                const std::string& what, int& componentType,
                                bool& normalized) const;
    template <class T>
    bool readPlain(int index, int type, std::initializer_list<int> componentTypes,
                   const std::string& what, int plainType, std::vector<T>& out) const;
    const unsigned char* viewData(int bufferView, size_t byteOffset, size_t elemSize, size_t count,
                                  size_t stride, const std::string& name) const;

    const tinygltf::Model& model_;
    std::string path_;
};

// Component type sets the spec (with KHR_mesh_quantization) allows.
namespace gltf_ct {
constexpr int kByte = TINYGLTF_COMPONENT_TYPE_BYTE, kUByte = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
              kShort = TINYGLTF_COMPONENT_TYPE_SHORT,
              kUShort = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
              kUInt = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, kFloat = TINYGLTF_COMPONENT_TYPE_FLOAT;
}

// Refuses (one line, naming the file and the extension) an `extensionsRequired` entry that
// toonkit does not implement.
void checkRequiredExtensions(const tinygltf::Model& model, const std::string& path);
void checkRequiredExtensions(const std::vector<std::string>& required, const std::string& path);

}  // namespace toonkit
