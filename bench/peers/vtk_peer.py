#!/usr/bin/python3
"""VTK 9 peer: vtkFixedPointVolumeRayCastMapper on the same volume, transfer function, camera,
image size and sample distance as an idvr example scene, timed over N frames.

Run under a virtual X server:  xvfb-run -a python3 bench/peers/vtk_peer.py --scene engine \
    --setup setup.json --frames 10 --out peer.png
The setup JSON comes from `idvr_bench --print-peer-setup=<scene>` (camera in VTK reader
coordinates). VTK has no per-object regions, so the peer renders one transfer function: the
union of the scene's transfer-function points (its objects are value ranges of one field, so
this is the scene's DVR appearance up to nearest-voxel membership at range edges).
Prints one JSON line: {"peer": "vtk", "median_ms": ..., "median_cpu_ms": ..., "frames": [...],
"cpu_frames": [...], "likeness": {...} (with --like: how alike idvr's image of the same view is,
and how alike it is mirrored)}.
"""
import argparse
import json
import os
import re
import statistics
import sys
import time

import vtk  # Debian: python3-vtk9


def load_jsonc(path):
    text = open(path, encoding="utf-8").read()
    # The example scenes allow // comments outside strings; none of their strings holds "//".
    text = re.sub(r"^\s*//.*$", "", text, flags=re.M)
    text = re.sub(r"\s//[^\n\"]*$", "", text, flags=re.M)
    return json.loads(text)


def merged_points(scene):
    points = []
    for obj in scene.get("objects", []) + [scene.get("rest", {})]:
        points += obj.get("transfer_function", {}).get("points", [])
    points.sort(key=lambda p: p[0])
    return points


def reader_for(scene_name, data_dir, setup):
    if scene_name == "engine":
        reader = vtk.vtkPNGReader()
        reader.SetFilePrefix(os.path.join(data_dir, "engine", "slice"))
        reader.SetFilePattern("%s%04d.png")
        nx, ny, nz = setup["dims"]
        reader.SetDataExtent(0, nx - 1, 0, ny - 1, 1, nz)  # files slice0001..slice0256
        reader.SetDataSpacing(*setup["spacing"])
        reader.Update()
        # Shift the extent to start at slice index 0 as idvr numbers them.
        change = vtk.vtkImageChangeInformation()
        change.SetInputConnection(reader.GetOutputPort())
        change.SetOutputExtentStart(0, 0, 0)
        change.SetOutputOrigin(0, 0, 0)
        change.Update()
        # idvr puts a slice's file row 0 (its top row) at y = 0. VTK 9.1's vtkPNGReader puts it at
        # y = ny - 1 whatever SetFileLowerLeft says (checked voxel by voxel against the files), so
        # without this flip the peer renders the engine mirrored: another view, other work.
        flip = vtk.vtkImageFlip()
        flip.SetInputConnection(change.GetOutputPort())
        flip.SetFilteredAxis(1)
        flip.Update()
        return flip
    if scene_name == "ct-head":
        reader = vtk.vtkNIFTIImageReader()
        reader.SetFileName(os.path.join(data_dir, "ct-head", "ct_head.nii.gz"))
        reader.Update()
        change = vtk.vtkImageChangeInformation()
        change.SetInputConnection(reader.GetOutputPort())
        change.SetOutputOrigin(0, 0, 0)
        change.Update()
        return change
    raise SystemExit(f"vtk_peer: unknown scene {scene_name!r} (engine, ct-head)")


def luminance(image, srgb):
    """Linear luminance of each pixel's RGB (bottom row first, as VTK holds images)."""
    scalars = image.GetPointData().GetScalars()
    comps = scalars.GetNumberOfComponents()
    data = bytes(memoryview(scalars))
    def decode(v):  # idvr's PNGs are sRGB-encoded; VTK's frame holds its linear values
        c = v / 255.0
        if not srgb:
            return c
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4
    lut = [decode(v) for v in range(256)]
    return [0.2126 * lut[data[i]] + 0.7152 * lut[data[i + 1]] + 0.0722 * lut[data[i + 2]]
            for i in range(0, len(data), comps)]


def srgb_encoded(image):
    """An RGB copy of VTK's frame with its linear values sRGB-encoded, as idvr's PNG is, so that
    the two halves of the side-by-side image are shown alike (decoded by the same display)."""
    scalars = image.GetPointData().GetScalars()
    comps = scalars.GetNumberOfComponents()
    w, h, _ = image.GetDimensions()
    def encode(v):
        c = v / 255.0
        c = 12.92 * c if c <= 0.0031308 else 1.055 * c ** (1.0 / 2.4) - 0.055
        return max(0, min(255, round(c * 255.0)))
    data = bytes(memoryview(scalars)).translate(bytes(encode(v) for v in range(256)))
    encoded = vtk.vtkImageData()
    encoded.SetDimensions(w, h, 1)
    encoded.AllocateScalars(vtk.VTK_UNSIGNED_CHAR, comps)
    memoryview(encoded.GetPointData().GetScalars()).cast("B")[:] = data
    rgb = vtk.vtkImageExtractComponents()
    rgb.SetInputData(encoded)
    rgb.SetComponents(0, 1, 2)
    rgb.Update()
    return rgb


def likeness(ours, theirs, covered=0.02):
    """How alike two luminance images are: the overlap of their covered pixels (luminance above
    `covered`), and the correlation and mean difference of luminance over the pixels either
    covers."""
    both = [i for i in range(len(ours)) if ours[i] > covered or theirs[i] > covered]
    if not both:
        return None
    inter = sum(1 for i in both if ours[i] > covered and theirs[i] > covered)
    a = [ours[i] for i in both]
    b = [theirs[i] for i in both]
    ma, mb = statistics.fmean(a), statistics.fmean(b)
    sab = sum((x - ma) * (y - mb) for x, y in zip(a, b))
    saa = sum((x - ma) ** 2 for x in a)
    sbb = sum((y - mb) ** 2 for y in b)
    corr = sab / (saa * sbb) ** 0.5 if saa > 0 and sbb > 0 else None
    return {"coverage_iou": inter / len(both), "luminance_correlation": corr,
            "mean_abs_luminance_difference": statistics.fmean(abs(x - y) for x, y in zip(a, b)),
            "pixels": len(both)}


def compare_with(ours_path, grab, side_path):
    """The likeness of idvr's image of the same view (a PNG) to the peer's frame, and of idvr's
    image mirrored left to right (what a flipped volume axis would look like: the check must
    tell the two apart). Writes both side by side (idvr left, VTK right, half size)."""
    reader = vtk.vtkPNGReader()
    reader.SetFileName(ours_path)
    reader.Update()
    ours_image, theirs_image = reader.GetOutput(), grab.GetOutput()
    w, h, _ = ours_image.GetDimensions()
    if (w, h) != tuple(theirs_image.GetDimensions()[:2]):
        raise SystemExit(f"vtk_peer: {ours_path} is {w}x{h}, the peer's frame "
                         f"{theirs_image.GetDimensions()[0]}x{theirs_image.GetDimensions()[1]}")
    ours = luminance(ours_image, srgb=True)
    theirs = luminance(theirs_image, srgb=False)
    mirrored = [ours[y * w + (w - 1 - x)] for y in range(h) for x in range(w)]
    result = likeness(ours, theirs) or {}
    other = likeness(mirrored, theirs) or {}
    result["mirrored_luminance_correlation"] = other.get("luminance_correlation")
    result["mirrored_coverage_iou"] = other.get("coverage_iou")
    if side_path:
        rgb = vtk.vtkImageExtractComponents()
        rgb.SetInputConnection(reader.GetOutputPort())
        rgb.SetComponents(0, 1, 2)
        append = vtk.vtkImageAppend()
        append.SetAppendAxis(0)
        append.AddInputConnection(rgb.GetOutputPort())
        theirs_shown = srgb_encoded(theirs_image)  # held: the pipeline does not own its producers
        append.AddInputConnection(theirs_shown.GetOutputPort())
        shrink = vtk.vtkImageShrink3D()
        shrink.SetInputConnection(append.GetOutputPort())
        shrink.SetShrinkFactors(2, 2, 1)
        shrink.AveragingOn()
        writer = vtk.vtkPNGWriter()
        tmp = side_path + ".part"
        writer.SetFileName(tmp)
        writer.SetInputConnection(shrink.GetOutputPort())
        writer.Write()
        os.replace(tmp, side_path)
    return result


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.dirname(os.path.dirname(here))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", required=True, choices=["engine", "ct-head"])
    ap.add_argument("--setup", required=True, help="JSON from idvr_bench --print-peer-setup")
    ap.add_argument("--data", default=os.environ.get("IDVR_DATA",
                                                     os.path.join(root, "..", "shared", "data")))
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--out", help="PNG of the last frame")
    ap.add_argument("--like", help="idvr's PNG of the same view (idvr render --mode dvr): print "
                    "how alike the two images are")
    ap.add_argument("--side", help="with --like: write idvr's image and the peer's side by side")
    args = ap.parse_args()

    setup = json.load(open(args.setup))
    scene = load_jsonc(os.path.join(root, "examples", args.scene + ".json"))
    vtk.vtkMultiThreader.SetGlobalMaximumNumberOfThreads(args.threads)
    source = reader_for(args.scene, args.data, setup)

    colour = vtk.vtkColorTransferFunction()
    opacity = vtk.vtkPiecewiseFunction()
    for value, r, g, b, a in merged_points(scene):
        colour.AddRGBPoint(value, r, g, b)
        opacity.AddPoint(value, a)
    shading = scene.get("render", {}).get("shading", {})
    prop = vtk.vtkVolumeProperty()
    prop.SetColor(colour)
    prop.SetScalarOpacity(opacity)
    prop.SetInterpolationTypeToLinear()
    prop.ShadeOn()
    prop.SetAmbient(shading.get("ambient", 0.3))
    prop.SetDiffuse(shading.get("diffuse", 0.7))
    prop.SetSpecular(shading.get("specular", 0.2))
    prop.SetSpecularPower(shading.get("shininess", 32.0))
    prop.SetScalarOpacityUnitDistance(setup["opacity_unit_distance"])

    mapper = vtk.vtkFixedPointVolumeRayCastMapper()
    mapper.SetInputConnection(source.GetOutputPort())
    mapper.SetAutoAdjustSampleDistances(False)
    mapper.SetSampleDistance(setup["sample_distance"])
    mapper.SetImageSampleDistance(1.0)
    mapper.SetNumberOfThreads(args.threads)

    volume = vtk.vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)
    renderer = vtk.vtkRenderer()
    renderer.AddVolume(volume)
    renderer.SetBackground(0, 0, 0)
    # The model's headlight: ambient k_a, diffuse k_d·|n·l|, specular k_s·|n·h|^p, all of a white
    # light at the eye. VTK scales a volume's ambient term by its lights' ambient colour, which is
    # black in the light the renderer makes by itself, so without this VTK drops k_a: ct-head's
    # frame then came out at about 0.6 of idvr's linear luminance (k_a = 0.3 of the colour
    # missing on every shaded sample), with the transfer functions and opacities alike.
    light = vtk.vtkLight()
    light.SetLightTypeToHeadlight()
    light.SetIntensity(1.0)
    light.SetAmbientColor(1.0, 1.0, 1.0)
    light.SetDiffuseColor(1.0, 1.0, 1.0)
    light.SetSpecularColor(1.0, 1.0, 1.0)
    renderer.AddLight(light)
    camera = renderer.GetActiveCamera()
    camera.SetPosition(*setup["eye"])
    camera.SetFocalPoint(*setup["target"])
    camera.SetViewUp(*setup["up"])
    camera.SetViewAngle(setup["fov"])
    renderer.ResetCameraClippingRange()
    window = vtk.vtkRenderWindow()
    window.SetOffScreenRendering(True)
    window.SetSize(args.size, args.size)
    window.AddRenderer(renderer)

    window.Render()  # first frame builds the mapper's tables; not timed
    frames, cpu_frames = [], []
    for _ in range(args.frames):
        # Nudge the camera by nothing but a modified time so every frame is recast.
        camera.Modified()
        start, start_cpu = time.perf_counter(), time.process_time()
        window.Render()
        frames.append((time.perf_counter() - start) * 1000.0)
        # All threads of this process: on a shared machine wall time includes waiting for a core.
        cpu_frames.append((time.process_time() - start_cpu) * 1000.0)
    grab = vtk.vtkWindowToImageFilter()
    grab.SetInput(window)
    grab.ReadFrontBufferOff()
    grab.Update()
    alike = compare_with(args.like, grab, args.side) if args.like else None
    if args.out:
        writer = vtk.vtkPNGWriter()
        tmp = args.out + ".part"
        writer.SetFileName(tmp)
        writer.SetInputConnection(grab.GetOutputPort())
        writer.Write()
        os.replace(tmp, args.out)  # never leave a half-written image behind
    print(json.dumps({"peer": "vtk", "scene": args.scene, "threads": args.threads,
                      "size": args.size, "median_ms": statistics.median(frames),
                      "median_cpu_ms": statistics.median(cpu_frames),
                      "frames": [round(f, 3) for f in frames],
                      "cpu_frames": [round(f, 3) for f in cpu_frames],
                      "vtk": vtk.vtkVersion.GetVTKVersion(), "likeness": alike}))


if __name__ == "__main__":
    sys.exit(main())
