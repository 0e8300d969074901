// A small OpenFX host built on the OpenFX HostSupport library (shipped in the openfx-sys crate's
// source), used to show that a host we did not write loads, describes and renders SpriteGraph.
//
// Usage: sg-hostsupport PLUGIN_DIR GRAPH_FILE OUT_DIR
//   Scans PLUGIN_DIR for bundles, creates org.spritegraph.SpriteGraph in the filter context over a
//   generated 64x48 RGBA 8-bit background, sets graphFile, startPosition, startScale and
//   spriteColour (as filmed), renders frames 0..2 and writes OUT_DIR/bg_N.rgba and out_N.rgba
//   (raw RGBA8, rows bottom to top). Prints one "key value" line per fact on stdout.
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "ofxCore.h"
#include "ofxImageEffect.h"
// HostSupport headers depend on each other in this order.
#include "ofxhBinary.h"
#include "ofxhPropertySuite.h"
#include "ofxhClip.h"
#include "ofxhParam.h"
#include "ofxhMemory.h"
#include "ofxhImageEffect.h"
#include "ofxhPluginAPICache.h"
#include "ofxhPluginCache.h"
#include "ofxhHost.h"
#include "ofxhImageEffectAPI.h"

namespace sg {

const int kW = 64, kH = 48;
using namespace OFX::Host;

// Deterministic background; the Rust test reads it back from bg_N.rgba rather than recomputing.
unsigned char bgValue(int x, int y, int c, int t) {
  switch (c) {
    case 0: return (unsigned char)((x * 4 + t * 10) & 0xff);
    case 1: return (unsigned char)((y * 5) & 0xff);
    case 2: return (unsigned char)(((x + y) * 3) & 0xff);
    default: return 255;
  }
}

std::string g_persistent;

// ---------------------------------------------------------------- parameters: plain stored values
template <class Base, class T>
class Value : public Base {
 public:
  T v;
  Value(Param::Descriptor& d, Param::SetInstance* s, T init) : Base(d, s), v(init) {}
  OfxStatus get(T& out) override { out = v; return kOfxStatOK; }
  OfxStatus get(OfxTime, T& out) override { out = v; return kOfxStatOK; }
  OfxStatus set(T x) override { v = x; return kOfxStatOK; }
  OfxStatus set(OfxTime, T x) override { v = x; return kOfxStatOK; }
};

class Dbl : public Value<Param::DoubleInstance, double> {
 public:
  using Value::Value;
  OfxStatus derive(OfxTime, double& d) override { d = 0; return kOfxStatOK; }
  OfxStatus integrate(OfxTime t1, OfxTime t2, double& d) override { d = v * (t2 - t1); return kOfxStatOK; }
};

class Dbl2 : public Param::Double2DInstance {
 public:
  double x, y;
  Dbl2(Param::Descriptor& d, Param::SetInstance* s, double x0, double y0) : Param::Double2DInstance(d, s), x(x0), y(y0) {}
  OfxStatus get(double& a, double& b) override { a = x; b = y; return kOfxStatOK; }
  OfxStatus get(OfxTime, double& a, double& b) override { a = x; b = y; return kOfxStatOK; }
  OfxStatus set(double a, double b) override { x = a; y = b; return kOfxStatOK; }
  OfxStatus set(OfxTime, double a, double b) override { x = a; y = b; return kOfxStatOK; }
};

class Str : public Param::StringInstance {
 public:
  std::string v;
  Str(Param::Descriptor& d, Param::SetInstance* s) : Param::StringInstance(d, s) {}
  OfxStatus get(std::string& out) override { out = v; return kOfxStatOK; }
  OfxStatus get(OfxTime, std::string& out) override { out = v; return kOfxStatOK; }
  OfxStatus set(const char* x) override { v = x ? x : ""; return kOfxStatOK; }
  OfxStatus set(OfxTime, const char* x) override { v = x ? x : ""; return kOfxStatOK; }
};

// ---------------------------------------------------------------- images and clips
class Img : public ImageEffect::Image {
 public:
  std::vector<unsigned char> pixels;
  Img(ImageEffect::ClipInstance& clip, const OfxRectI& b, std::vector<unsigned char> px)
      : ImageEffect::Image(clip, 1.0, 1.0, nullptr, b, b, (b.x2 - b.x1) * 4, kOfxImageFieldNone, "sg"), pixels(std::move(px)) {
    setPointerProperty(kOfxImagePropData, pixels.data());
  }
};

class Clip : public ImageEffect::ClipInstance {
 public:
  Img* output = nullptr;  // the host owns the output image during a render
  double renderTime = 0;
  Clip(ImageEffect::Instance* e, ImageEffect::ClipDescriptor& d) : ImageEffect::ClipInstance(e, d) {}
  const std::string& getUnmappedBitDepth() const override { static const std::string s(kOfxBitDepthByte); return s; }
  const std::string& getUnmappedComponents() const override { static const std::string s(kOfxImageComponentRGBA); return s; }
  const std::string& getPremult() const override { static const std::string s(kOfxImagePreMultiplied); return s; }
  double getAspectRatio() const override { return 1.0; }
  double getFrameRate() const override { return 25.0; }
  void getFrameRange(double& a, double& b) const override { a = 0; b = 2; }
  const std::string& getFieldOrder() const override { static const std::string s(kOfxImageFieldNone); return s; }
  bool getConnected() const override { return true; }
  double getUnmappedFrameRate() const override { return 25.0; }
  void getUnmappedFrameRange(double& a, double& b) const override { a = 0; b = 2; }
  bool getContinuousSamples() const override { return false; }
  OfxRectD getRegionOfDefinition(OfxTime) const override { OfxRectD r = {0, 0, (double)kW, (double)kH}; return r; }
  ImageEffect::Image* getImage(OfxTime time, const OfxRectD*) override {
    OfxRectI b = {0, 0, kW, kH};
    if (isOutput()) {
      if (output) output->addReference();
      return output;
    }
    std::vector<unsigned char> px(kW * kH * 4);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x)
        for (int c = 0; c < 4; ++c) px[(y * kW + x) * 4 + c] = bgValue(x, y, c, (int)time);
    return new Img(*this, b, px);
  }
#ifdef OFX_SUPPORTS_OPENGLRENDER
  ImageEffect::Texture* loadTexture(OfxTime, const char*, const OfxRectD*) override { return nullptr; }
#endif
};

// ---------------------------------------------------------------- the effect instance
class Effect : public ImageEffect::Instance {
 public:
  Effect(ImageEffect::ImageEffectPlugin* p, ImageEffect::Descriptor& d, const std::string& ctx)
      : ImageEffect::Instance(p, d, ctx, false) {}

  ImageEffect::ClipInstance* newClipInstance(ImageEffect::Instance* e, ImageEffect::ClipDescriptor* d, int) override { return new Clip(e, *d); }

  Param::Instance* newParam(const std::string&, Param::Descriptor& d) override {
    Property::Set& p = d.getProperties();
    const std::string& t = d.getType();
    if (t == kOfxParamTypeInteger) return new Value<Param::IntegerInstance, int>(d, this, p.getIntProperty(kOfxParamPropDefault));
    if (t == kOfxParamTypeChoice) return new Value<Param::ChoiceInstance, int>(d, this, p.getIntProperty(kOfxParamPropDefault));
    if (t == kOfxParamTypeBoolean) return new Value<Param::BooleanInstance, bool>(d, this, p.getIntProperty(kOfxParamPropDefault) != 0);
    if (t == kOfxParamTypeDouble) return new Dbl(d, this, p.getDoubleProperty(kOfxParamPropDefault));
    if (t == kOfxParamTypeDouble2D) return new Dbl2(d, this, p.getDoubleProperty(kOfxParamPropDefault, 0) * kW, p.getDoubleProperty(kOfxParamPropDefault, 1) * kH);
    if (t == kOfxParamTypeString) return new Str(d, this);
    if (t == kOfxParamTypePushButton) return new Param::PushbuttonInstance(d, this);
    if (t == kOfxParamTypeGroup) return new Param::GroupInstance(d, this);
    if (t == kOfxParamTypePage) return new Param::PageInstance(d, this);
    return nullptr;
  }

  OfxStatus editBegin(const std::string&) override { return kOfxStatOK; }
  OfxStatus editEnd() override { return kOfxStatOK; }
  OfxStatus vmessage(const char* type, const char*, const char* fmt, va_list args) override {
    char buf[4096];
    vsnprintf(buf, sizeof buf, fmt, args);
    std::cout << "message " << type << " " << buf << "\n";
    return kOfxStatOK;
  }
  OfxStatus setPersistentMessage(const char*, const char*, const char* fmt, va_list args) override {
    char buf[4096];
    vsnprintf(buf, sizeof buf, fmt, args);
    g_persistent = buf;
    return kOfxStatOK;
  }
  OfxStatus clearPersistentMessage() override { g_persistent.clear(); return kOfxStatOK; }
  const std::string& getDefaultOutputFielding() const override { static const std::string s(kOfxImageFieldNone); return s; }
  void getProjectSize(double& x, double& y) const override { x = kW; y = kH; }
  void getProjectOffset(double& x, double& y) const override { x = 0; y = 0; }
  void getProjectExtent(double& x, double& y) const override { x = kW; y = kH; }
  double getProjectPixelAspectRatio() const override { return 1.0; }
  double getEffectDuration() const override { return 3.0; }
  double getFrameRate() const override { return 25.0; }
  double getFrameRecursive() const override { return 0.0; }
  void getRenderScaleRecursive(double& x, double& y) const override { x = y = 1.0; }
  void progressStart(const std::string&, const std::string&) override {}
  void progressEnd() override {}
  bool progressUpdate(double) override { return true; }
  double timeLineGetTime() override { return 0; }
  void timeLineGotoTime(double) override {}
  void timeLineGetBounds(double& a, double& b) override { a = 0; b = 2; }
};

class Host : public ImageEffect::Host {
 public:
  Host() {
    _properties.setStringProperty(kOfxPropName, "org.spritegraph.HostSupportDriver");
    _properties.setStringProperty(kOfxPropLabel, "SpriteGraph HostSupport driver");
    _properties.setIntProperty(kOfxImageEffectHostPropIsBackground, 1);
    _properties.setIntProperty(kOfxImageEffectPropSupportsOverlays, 0);
    _properties.setIntProperty(kOfxImageEffectPropSupportsMultiResolution, 1);
    _properties.setIntProperty(kOfxImageEffectPropSupportsTiles, 1);
    _properties.setIntProperty(kOfxImageEffectPropTemporalClipAccess, 0);
    _properties.setStringProperty(kOfxImageEffectPropSupportedComponents, kOfxImageComponentRGBA, 0);
    _properties.setStringProperty(kOfxImageEffectPropSupportedComponents, kOfxImageComponentAlpha, 1);
    _properties.setStringProperty(kOfxImageEffectPropSupportedContexts, kOfxImageEffectContextFilter, 0);
    _properties.setStringProperty(kOfxImageEffectPropSupportedContexts, kOfxImageEffectContextGeneral, 1);
    _properties.setIntProperty(kOfxImageEffectPropSupportsMultipleClipDepths, 0);
    _properties.setIntProperty(kOfxImageEffectPropSupportsMultipleClipPARs, 0);
    _properties.setIntProperty(kOfxImageEffectPropSetableFrameRate, 0);
    _properties.setIntProperty(kOfxImageEffectPropSetableFielding, 0);
    _properties.setIntProperty(kOfxParamHostPropSupportsCustomInteract, 0);
    _properties.setIntProperty(kOfxParamHostPropSupportsStringAnimation, 0);
    _properties.setIntProperty(kOfxParamHostPropMaxParameters, -1);
    _properties.setIntProperty(kOfxParamHostPropMaxPages, 0);
  }
  ImageEffect::Instance* newInstance(void*, ImageEffect::ImageEffectPlugin* p, ImageEffect::Descriptor& d, const std::string& ctx) override {
    return new Effect(p, d, ctx);
  }
  ImageEffect::Descriptor* makeDescriptor(ImageEffect::ImageEffectPlugin* p) override { return new ImageEffect::Descriptor(p); }
  ImageEffect::Descriptor* makeDescriptor(const ImageEffect::Descriptor& root, ImageEffect::ImageEffectPlugin* p) override { return new ImageEffect::Descriptor(root, p); }
  ImageEffect::Descriptor* makeDescriptor(const std::string& bundle, ImageEffect::ImageEffectPlugin* p) override { return new ImageEffect::Descriptor(bundle, p); }
  OfxStatus vmessage(const char* type, const char*, const char* fmt, va_list args) override {
    char buf[4096];
    vsnprintf(buf, sizeof buf, fmt, args);
    std::cout << "message " << type << " " << buf << "\n";
    return kOfxStatOK;
  }
  OfxStatus setPersistentMessage(const char* t, const char* i, const char* f, va_list a) override { return vmessage(t, i, f, a); }
  OfxStatus clearPersistentMessage() override { return kOfxStatOK; }
  OfxStatus multiThread(OfxThreadFunctionV1 func, unsigned int n, void* arg)  {
    for (unsigned int i = 0; i < n; ++i) func(i, n, arg);
    return kOfxStatOK;
  }
  OfxStatus multiThreadNumCPUS(unsigned int* n) const  { *n = 1; return kOfxStatOK; }
  OfxStatus multiThreadIndex(unsigned int* i) const  { *i = 0; return kOfxStatOK; }
  int multiThreadIsSpawnedThread() const  { return 0; }
  OfxStatus mutexCreate(OfxMutexHandle* m, int)  { *m = nullptr; return kOfxStatOK; }
  OfxStatus mutexDestroy(const OfxMutexHandle)  { return kOfxStatOK; }
  OfxStatus mutexLock(const OfxMutexHandle)  { return kOfxStatOK; }
  OfxStatus mutexUnLock(const OfxMutexHandle)  { return kOfxStatOK; }
  OfxStatus mutexTryLock(const OfxMutexHandle)  { return kOfxStatOK; }
  OfxStatus flushOpenGLResources() const  { return kOfxStatOK; }
};

bool writeRaw(const std::string& path, const unsigned char* px, size_t n) {
  std::ofstream f(path.c_str(), std::ios::binary);
  f.write(reinterpret_cast<const char*>(px), n);
  return bool(f);
}

int run(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: sg-hostsupport PLUGIN_DIR GRAPH_FILE OUT_DIR\n";
    return 2;
  }
  const std::string out = argv[3];
  PluginCache::getPluginCache()->setCacheVersion("spritegraphHostSupportV1");
  PluginCache::getPluginCache()->addFileToPath(argv[1]);
  Host host;
  ImageEffect::PluginCache cache(host);
  cache.registerInCache(*PluginCache::getPluginCache());
  PluginCache::getPluginCache()->scanPluginFiles();
  ImageEffect::ImageEffectPlugin* plugin = cache.getPluginById("org.spritegraph.SpriteGraph");
  if (!plugin) {
    std::cout << "found 0\n";
    return 1;
  }
  std::cout << "found 1\n";
  std::cout << "label " << plugin->getDescriptor().getProps().getStringProperty(kOfxPropLabel) << "\n";
  std::cout << "version " << plugin->getVersionMajor() << "." << plugin->getVersionMinor() << "\n";

  std::unique_ptr<ImageEffect::Instance> inst(plugin->createInstance(kOfxImageEffectContextFilter, nullptr));
  if (!inst) {
    std::cout << "instance 0\n";
    return 1;
  }
  // Set parameters before createInstance, as a host loading a saved project does.
  dynamic_cast<Str*>(inst->getParam("graphFile"))->v = argv[2];
  Dbl2* pos = dynamic_cast<Dbl2*>(inst->getParam("startPosition"));
  pos->x = 30;
  pos->y = 10;
  dynamic_cast<Dbl*>(inst->getParam("startScale"))->v = 2.0;
  dynamic_cast<Value<Param::ChoiceInstance, int>*>(inst->getParam("spriteColour"))->v = 1;
  // Frames before startFrame hold the start sprite: a static composite to compare against.
  dynamic_cast<Value<Param::IntegerInstance, int>*>(inst->getParam("startFrame"))->v = 1000;
  std::cout << "create " << inst->createInstanceAction() << "\n";
  std::cout << "prefs " << (inst->getClipPreferences() ? 1 : 0) << "\n";

  OfxPointD scale = {1.0, 1.0};
  OfxRectD rod;
  std::cout << "rod_status " << inst->getRegionOfDefinitionAction(0, scale, rod) << "\n";
  std::cout << "rod " << rod.x1 << " " << rod.y1 << " " << rod.x2 << " " << rod.y2 << "\n";
  std::cout << "begin " << inst->beginRenderAction(0, 2, 1, false, scale, true, false) << "\n";
  Clip* output = dynamic_cast<Clip*>(inst->getClip("Output"));
  Clip* source = dynamic_cast<Clip*>(inst->getClip("Source"));
  for (int t = 0; t <= 2; ++t) {
    OfxRectI window = {0, 0, kW, kH};
    OfxRectD region = {0, 0, (double)kW, (double)kH};
    std::map<ImageEffect::ClipInstance*, OfxRectD> rois;
    std::cout << "roi_status " << inst->getRegionOfInterestAction(t, scale, region, rois) << "\n";
    OfxRectI b = {0, 0, kW, kH};
    std::unique_ptr<Img> img(new Img(*output, b, std::vector<unsigned char>(kW * kH * 4, 0)));
    output->output = img.get();
    OfxStatus st = inst->renderAction(t, kOfxImageFieldNone, window, scale, true, false, false);
    output->output = nullptr;
    std::cout << "render " << t << " " << st << "\n";
    std::unique_ptr<ImageEffect::Image> bg(source->getImage(t, nullptr));
    Img* bgi = dynamic_cast<Img*>(bg.get());
    writeRaw(out + "/bg_" + std::to_string(t) + ".rgba", bgi->pixels.data(), bgi->pixels.size());
    writeRaw(out + "/out_" + std::to_string(t) + ".rgba", img->pixels.data(), img->pixels.size());
  }
  std::cout << "end " << inst->endRenderAction(0, 2, 1, false, scale, true, false) << "\n";
  std::cout << "persistent " << (g_persistent.empty() ? "none" : g_persistent) << "\n";
  inst.reset();
  PluginCache::clearPluginCache();
  return 0;
}

}  // namespace sg

int main(int argc, char** argv) { return sg::run(argc, argv); }
