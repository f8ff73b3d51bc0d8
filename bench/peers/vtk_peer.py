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
"cpu_frames": [...]}.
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
        reader.SetFileLowerLeft(True)  # file row 0 is index row 0, as idvr reads it
        reader.SetDataSpacing(*setup["spacing"])
        reader.Update()
        # Shift the extent to start at slice index 0 as idvr numbers them.
        change = vtk.vtkImageChangeInformation()
        change.SetInputConnection(reader.GetOutputPort())
        change.SetOutputExtentStart(0, 0, 0)
        change.SetOutputOrigin(0, 0, 0)
        change.Update()
        return change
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
    if args.out:
        grab = vtk.vtkWindowToImageFilter()
        grab.SetInput(window)
        grab.ReadFrontBufferOff()
        grab.Update()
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
                      "vtk": vtk.vtkVersion.GetVTKVersion()}))


if __name__ == "__main__":
    sys.exit(main())
