// The "objects" and "rest" sections of a scene file: regions, appearance, transfer functions.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "idvr/error.hpp"
#include "idvr/mesh.hpp"
#include "scene_internal.hpp"

namespace idvr::scene_detail {

namespace {

using json_input::formatNumber;
using json_input::Node;

// Rethrows an error from a file the scene refers to (a preset, a mesh) at the scene's key.
template <typename Read>
auto readReferenced(const Node& where, Read&& read) {
  try {
    return read();
  } catch (const InputError& e) {
    if (e.file() == where.file()) throw;  // already about the scene itself
    where.fail(e.what());
  } catch (const std::invalid_argument& e) {
    where.fail(e.what());
  }
}

float unitInterval(const Node& node, const char* what) {
  const double v = node.number();
  if (v < 0.0 || v > 1.0)
    node.fail(std::string(what) + " must be in [0, 1], got " + formatNumber(v));
  return float(v);
}

// [[value, a], ...] with strictly increasing values: a piecewise-linear opacity.
std::vector<std::pair<float, float>> readOpacityPoints(const Node& node) {
  std::vector<std::pair<float, float>> out;
  for (const Node& p : node.elements(1)) {
    const std::vector<Node> e = p.elementsExactly(2);
    const float x = e[0].numberAsFloat();
    if (!out.empty() && !(x > out.back().first))
      e[0].fail("opacity point values must be strictly increasing (" + formatNumber(x) + " after " +
                formatNumber(out.back().first) + ")");
    out.emplace_back(x, unitInterval(e[1], "opacity"));
  }
  return out;
}

float interpolateOpacity(const std::vector<std::pair<float, float>>& points, float x) {
  if (x <= points.front().first) return points.front().second;
  if (x >= points.back().first) return points.back().second;
  const auto upper = std::upper_bound(points.begin(), points.end(), x,
                                      [](float v, const auto& p) { return v < p.first; });
  const auto& b = *upper;
  const auto& a = *(upper - 1);
  return a.second + (x - a.first) / (b.first - a.first) * (b.second - a.second);
}

TransferFunction parsePoints(const Node& node) {
  std::vector<ControlPoint> points;
  for (const Node& p : node.elements(1)) {
    const std::vector<Node> e = p.elementsExactly(5);
    ControlPoint cp;
    cp.value = e[0].numberAsFloat();
    if (!points.empty() && !(cp.value > points.back().value))
      e[0].fail("transfer function values must be strictly increasing (" + formatNumber(cp.value) +
                " after " + formatNumber(points.back().value) + ")");
    for (int c = 0; c < 4; ++c) cp.rgba[c] = unitInterval(e[1 + c], c < 3 ? "colour" : "opacity");
    points.push_back(cp);
  }
  return TransferFunction(std::move(points));
}

TransferFunction parsePreset(const Node& node, const SceneParseContext& context) {
  const Node presetNode = node["preset"];
  const std::string name = node.has("name") ? node["name"].string() : "";
  float constantOpacity = 1.0f;
  std::vector<std::pair<float, float>> opacity;
  if (const auto o = node.find("opacity")) {
    if (o->isNumber())
      constantOpacity = unitInterval(*o, "opacity");
    else
      opacity = readOpacityPoints(*o);
  }
  const std::filesystem::path file = context.resolvePath(presetNode);
  TransferFunction preset =
      readReferenced(presetNode, [&] { return readParaViewPreset(file, name, constantOpacity); });
  std::vector<ControlPoint> points = preset.points();

  if (const auto range = node.find("range")) {
    const std::vector<Node> e = range->elementsExactly(2);
    const float lo = e[0].numberAsFloat(), hi = e[1].numberAsFloat();
    if (!(lo < hi)) range->fail("range must have min < max");
    const float x0 = points.front().value, x1 = points.back().value;
    for (ControlPoint& p : points)
      p.value = points.size() == 1 ? lo : lo + (p.value - x0) / (x1 - x0) * (hi - lo);
  }
  if (!opacity.empty()) {
    // Colour and opacity are both piecewise linear: sample both on the union of their knots.
    const TransferFunction colours(points);
    std::vector<float> xs;
    for (const ControlPoint& p : points) xs.push_back(p.value);
    for (const auto& o : opacity) xs.push_back(o.first);
    std::sort(xs.begin(), xs.end());
    xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
    points.clear();
    for (float x : xs)
      points.push_back(
          {x, glm::vec4(glm::vec3(colours.evaluate(x)), interpolateOpacity(opacity, x))});
  }
  return readReferenced(node, [&] { return TransferFunction(std::move(points)); });
}

TransferFunction parseTransferFunction(const Node& node, const SceneParseContext& context) {
  node.expectObject({"points", "preset", "name", "opacity", "range"});
  const bool hasPoints = node.has("points"), hasPreset = node.has("preset");
  if (hasPoints == hasPreset) node.fail("needs exactly one of 'points' and 'preset'");
  if (hasPoints) {
    for (const char* key : {"name", "opacity", "range"})
      if (node.has(key)) node[key].fail(std::string("'") + key + "' only applies to a 'preset'");
    const Node points = node["points"];
    return readReferenced(points, [&] { return parsePoints(points); });
  }
  return parsePreset(node, context);
}

LocalStyle parseStyle(const Node& node) {
  return node.choice<LocalStyle>({{"dvr", LocalStyle::Dvr},
                                  {"mip", LocalStyle::Mip},
                                  {"xray", LocalStyle::Xray},
                                  {"contour", LocalStyle::Contour}},
                                 "style");
}

ContourSettings parseContour(const Node& node) {
  node.expectObject({"sharpness", "gradient_low", "gradient_high", "colour"});
  ContourSettings c;
  c.sharpness = float(node.number("sharpness", c.sharpness));
  c.gradientLow = float(node.number("gradient_low", c.gradientLow));
  c.gradientHigh = float(node.number("gradient_high", c.gradientHigh));
  if (const auto colour = node.find("colour")) c.colour = colour->colour();
  return c;
}

const char* schemeName(SparsenessScheme scheme) {
  switch (scheme) {
    case SparsenessScheme::Opacity: return "opacity";
    case SparsenessScheme::ScreenDoor: return "screen-door";
    case SparsenessScheme::Thinning: return "thinning";
    case SparsenessScheme::Style: return "style";
  }
  return "?";
}

Sparseness parseSparseness(const Node& node, std::vector<std::string>& warnings) {
  node.expectObject(
      {"scheme", "saturation", "style", "period", "minimum", "thinning_surface_fraction"});
  Sparseness s;
  if (const auto scheme = node.find("scheme"))
    s.scheme = scheme->choice<SparsenessScheme>({{"opacity", SparsenessScheme::Opacity},
                                                 {"screen-door", SparsenessScheme::ScreenDoor},
                                                 {"thinning", SparsenessScheme::Thinning},
                                                 {"style", SparsenessScheme::Style}},
                                                "sparseness scheme");
  s.saturation = node.boolean("saturation", s.saturation);
  if (const auto style = node.find("style")) s.sparseStyle = parseStyle(*style);
  // The screen-door order is a table of period^3 ranks: 32 keeps it at 32768 entries.
  if (const auto period = node.find("period")) s.screenDoorPeriod = int(period->integer(1, 32));
  s.minimum = float(node.number("minimum", s.minimum));
  s.thinningSurfaceFraction = node.number("thinning_surface_fraction", s.thinningSurfaceFraction);
  // A setting of another scheme is accepted (a scene may switch schemes back and forth) but
  // does nothing, which a user should hear about.
  const struct {
    const char* key;
    SparsenessScheme scheme;
  } owned[] = {{"saturation", SparsenessScheme::Opacity},
               {"period", SparsenessScheme::ScreenDoor},
               {"thinning_surface_fraction", SparsenessScheme::Thinning},
               {"style", SparsenessScheme::Style}};
  for (const auto& setting : owned)
    if (node.has(setting.key) && s.scheme != setting.scheme)
      warnings.push_back(node.file() + ": " + node.path() + "/" + setting.key +
                         ": has no effect: it belongs to the '" + schemeName(setting.scheme) +
                         "' scheme, and the scheme is '" + schemeName(s.scheme) + "'");
  return s;
}

// The default field: the first field volume in file order.
int defaultField(const Node& object, const SceneParseContext& context) {
  for (std::size_t i = 0; i < context.volumeRoles.size(); ++i)
    if (context.volumeRoles[i] == VolumeRole::Field) return int(i);
  object.fail("no field volume to render; add a volume without \"role\": \"labels\"");
}

Appearance parseAppearance(const Node& object, const SceneParseContext& context) {
  Appearance a;
  if (const auto field = object.find("field"))
    a.field = context.volumeReference(*field, VolumeRole::Field, "'field'");
  else
    a.field = defaultField(object, context);
  a.transferFunction = parseTransferFunction(object["transfer_function"], context);
  a.shading = object.boolean("shading", a.shading);
  if (const auto style = object.find("style")) a.style = parseStyle(*style);
  if (const auto contour = object.find("contour")) a.contour = parseContour(*contour);
  return a;
}

double positive(const Node& node, const char* what) {
  const double v = node.number();
  if (!(v > 0.0)) node.fail(std::string(what) + " must be positive, got " + formatNumber(v));
  return v;
}

// A tolerance of the radius or more gives the coarsest tessellation (a triangular prism, an
// icosahedron), whatever its value: accepted, since it is a valid mesh, but likely a tolerance
// meant in other units, which the user should hear about.
double proxyTolerance(const Node& proxy, double radius, const char* shape, const char* coarsest,
                      std::vector<std::string>& warnings) {
  if (!proxy.has("tolerance")) return radius / 1000.0;
  const Node node = proxy["tolerance"];
  const double tolerance = positive(node, "tolerance");
  if (tolerance >= radius)
    warnings.push_back(node.file() + ": " + node.path() + ": tolerance " + formatNumber(tolerance) +
                       " is not below the " + shape + "'s radius " + formatNumber(radius) +
                       ", so the proxy is the coarsest " + shape + " mesh there is (" + coarsest +
                       "); the tolerance is the largest distance of the mesh from the true " +
                       "surface, in world units");
  return tolerance;
}

// Boxes and meshes are used as given: a tolerance there is checked but does nothing.
void unusedTolerance(const Node& proxy, const char* what, std::vector<std::string>& warnings) {
  if (!proxy.has("tolerance")) return;
  const Node node = proxy["tolerance"];
  positive(node, "tolerance");
  warnings.push_back(node.file() + ": " + node.path() + ": has no effect: a " + what +
                     " is used as it is, only cylinders and spheres are tessellated");
}

// Tessellation limits (a tolerance too fine for the radius) are reported at the scene's key.
template <typename Tessellate>
TriangleMesh tessellate(const Node& proxy, const Node& shape, Tessellate&& run) {
  try {
    return run();
  } catch (const InputError& e) {
    const bool atTolerance = e.field() == "tolerance" && proxy.has("tolerance");
    (atTolerance ? proxy["tolerance"] : shape).fail(json_input::bareMessage(e));
  }
}

std::vector<ProxyKeyframe> parseKeyframes(const Node& node) {
  std::vector<ProxyKeyframe> keys;
  for (const Node& k : node.elements()) {
    k.expectObject({"time", "translate", "rotate", "scale"});
    ProxyKeyframe key;
    const Node time = k["time"];
    key.time = time.number();
    if (!keys.empty() && !(key.time > keys.back().time))
      time.fail("keyframe times must be strictly increasing (" + formatNumber(key.time) +
                " after " + formatNumber(keys.back().time) + ")");
    if (const auto t = k.find("translate")) key.translate = t->vec3();
    if (const auto r = k.find("rotate")) key.rotateDegrees = r->vec3();
    if (const auto s = k.find("scale")) {
      key.scale = s->vec3();
      if (!(key.scale.x > 0 && key.scale.y > 0 && key.scale.z > 0))
        s->fail("scale components must be positive");
    }
    keys.push_back(key);
  }
  return keys;
}

ProxyRegion parseProxy(const Node& node, const SceneParseContext& context,
                       std::vector<std::string>& warnings) {
  node.expectObject({"cylinder", "sphere", "box", "mesh", "tolerance", "keyframes"});
  ProxyRegion proxy;
  int shapes = 0;
  for (const char* key : {"cylinder", "sphere", "box", "mesh"}) shapes += node.has(key) ? 1 : 0;
  if (shapes != 1) node.fail("needs exactly one of 'cylinder', 'sphere', 'box' and 'mesh'");

  if (const auto c = node.find("cylinder")) {
    c->expectObject({"base", "top", "radius"});
    const glm::dvec3 base = (*c)["base"].vec3(), top = (*c)["top"].vec3();
    const double radius = positive((*c)["radius"], "radius");
    if (!(glm::length(top - base) > 1e-9 * std::max(1.0, radius)))
      c->fail("degenerate cylinder: base and top coincide, so the axis has no direction");
    const double tolerance =
        proxyTolerance(node, radius, "cylinder", "a triangular prism", warnings);
    proxy.mesh =
        tessellate(node, *c, [&] { return tessellateCylinder(base, top, radius, tolerance); });
    proxy.description = "cylinder r=" + formatNumber(radius);
  } else if (const auto s = node.find("sphere")) {
    s->expectObject({"centre", "radius"});
    const glm::dvec3 centre = (*s)["centre"].vec3();
    const double radius = positive((*s)["radius"], "radius");
    const double tolerance = proxyTolerance(node, radius, "sphere", "an icosahedron", warnings);
    proxy.mesh = tessellate(node, *s, [&] { return tessellateSphere(centre, radius, tolerance); });
    proxy.description = "sphere r=" + formatNumber(radius);
  } else if (const auto b = node.find("box")) {
    b->expectObject({"min", "max"});
    const glm::dvec3 lo = (*b)["min"].vec3(), hi = (*b)["max"].vec3();
    if (!(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z))
      b->fail("degenerate box: min must be below max on every axis");
    unusedTolerance(node, "box", warnings);
    proxy.mesh = tessellate(node, *b, [&] { return tessellateBox(lo, hi); });
    proxy.description = "box";
  } else {
    const Node meshNode = node["mesh"];
    const std::filesystem::path file = context.resolvePath(meshNode);
    unusedTolerance(node, "mesh", warnings);
    proxy.mesh = readReferenced(meshNode, [&] { return readMesh(file); });
    if (proxy.mesh.empty()) meshNode.fail("mesh " + file.string() + " has no triangles");
    proxy.description = "mesh " + file.filename().string();
  }
  if (const auto k = node.find("keyframes")) proxy.keyframes = parseKeyframes(*k);
  return proxy;
}

Region parseRegion(const Node& node, const SceneParseContext& context,
                   std::vector<std::string>& warnings) {
  node.expectObject({"labels", "value_range", "proxy"});
  int kinds = 0;
  for (const char* key : {"labels", "value_range", "proxy"}) kinds += node.has(key) ? 1 : 0;
  if (kinds != 1) node.fail("needs exactly one of 'labels', 'value_range' and 'proxy'");

  if (const auto l = node.find("labels")) {
    l->expectObject({"volume", "values"});
    LabelRegion region;
    region.volume = context.volumeReference((*l)["volume"], VolumeRole::Labels, "a label region");
    for (const Node& v : (*l)["values"].elements(1))
      region.labels.push_back(
          int(v.integer(std::numeric_limits<int>::min(), std::numeric_limits<int>::max())));
    return region;
  }
  if (const auto v = node.find("value_range")) {
    ValueRangeRegion region;
    for (const Node& r : v->elements(1)) {
      r.expectObject({"volume", "min", "max"});
      ValueRange range;
      range.volume = context.volumeReference(r["volume"], VolumeRole::Field, "a value range");
      range.lo = r["min"].numberAsFloat();
      range.hi = r["max"].numberAsFloat();
      if (range.lo > range.hi)
        r.fail("min " + formatNumber(range.lo) + " is above max " + formatNumber(range.hi));
      region.ranges.push_back(range);
    }
    return region;
  }
  return parseProxy(node["proxy"], context, warnings);
}

const char* styleName(LocalStyle style) {
  switch (style) {
    case LocalStyle::Dvr: return "dvr";
    case LocalStyle::Mip: return "mip";
    case LocalStyle::Xray: return "xray";
    case LocalStyle::Contour: return "contour";
  }
  return "?";
}

// Style settings that cannot change the picture: contour settings on an object that never
// renders a contour, and a style scheme whose sparse style is the object's own (the blend
// S dense + (1 - S) sparse is then the dense result, docs/model.md 9).
void warnUnusedStyleSettings(const Node& node, const Object& object,
                             std::vector<std::string>& warnings) {
  const Appearance& a = object.appearance;
  const Sparseness& sp = object.sparseness;
  const bool styleScheme = sp.scheme == SparsenessScheme::Style;
  if (const auto contour = node.find("contour");
      contour && a.style != LocalStyle::Contour &&
      !(styleScheme && sp.sparseStyle == LocalStyle::Contour))
    warnings.push_back(
        node.file() + ": " + contour->path() + ": has no effect: the object renders in the '" +
        styleName(a.style) + "' style" +
        (styleScheme ? std::string(" with the sparse style '") + styleName(sp.sparseStyle) + "'"
                     : std::string()) +
        ", and only the contour style reads these settings");
  if (styleScheme && sp.sparseStyle == a.style) {
    const Node sparseness = node["sparseness"];
    const auto at = sparseness.find("style");
    warnings.push_back(node.file() + ": " + (at ? at->path() : sparseness.path() + "/scheme") +
                       ": has no effect: the sparse style '" + styleName(sp.sparseStyle) +
                       "' is the object's own style, so the style scheme's blend is its dense "
                       "result at every level");
  }
}

}  // namespace

std::vector<Object> parseObjects(const Node& root, const SceneParseContext& context,
                                 std::vector<std::string>& warnings) {
  std::vector<Object> objects;
  if (const auto list = root.find("objects")) {
    for (const Node& node : list->elements()) {
      node.expectObject({"name", "importance", "region", "field", "transfer_function", "shading",
                         "style", "contour", "sparseness"});
      Object object;
      const Node name = node["name"];
      object.name = name.string();
      if (object.name.empty()) name.fail("object name is empty");
      object.importance = node.number("importance", object.importance);
      object.region = parseRegion(node["region"], context, warnings);
      object.appearance = parseAppearance(node, context);
      if (const auto s = node.find("sparseness")) object.sparseness = parseSparseness(*s, warnings);
      warnUnusedStyleSettings(node, object, warnings);
      objects.push_back(std::move(object));
    }
  }

  Object rest;
  rest.name = "rest";
  rest.region = RestRegion{};
  if (const auto node = root.find("rest")) {
    node->expectObject(
        {"field", "transfer_function", "shading", "style", "contour", "sparseness", "importance"});
    rest.importance = node->number("importance", rest.importance);
    rest.appearance = parseAppearance(*node, context);
    if (const auto s = node->find("sparseness")) rest.sparseness = parseSparseness(*s, warnings);
    warnUnusedStyleSettings(*node, rest, warnings);
  } else {
    // Invisible: an empty transfer function classifies everything as transparent.
    for (std::size_t i = 0; i < context.volumeRoles.size(); ++i) {
      if (context.volumeRoles[i] == VolumeRole::Field) {
        rest.appearance.field = int(i);
        break;
      }
    }
  }
  objects.push_back(std::move(rest));
  return objects;
}

std::string objectPath(const Scene& scene, std::size_t index) {
  if (index < scene.objects.size() && scene.objects[index].isRest()) return "/rest";
  return "/objects/" + std::to_string(index);
}

}  // namespace idvr::scene_detail
