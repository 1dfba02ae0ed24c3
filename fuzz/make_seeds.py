#!/usr/bin/env python3
"""Writes the seed corpora in fuzz/corpus/<target>/ (small files, a few KB each).

Seeds are minimal valid inputs modelled on the shipped suite (scenes/suite)
and on folders the simulator writes; run from anywhere: python3 fuzz/make_seeds.py
"""
import base64, json, os, struct, zlib

HERE = os.path.dirname(os.path.abspath(__file__))
SEP = b"\n--8<--\n"   # fuzz_util.h kPartSeparator


def out(target, name, data):
    d = os.path.join(HERE, "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def png(width, height, bit_depth, color_type, rows, palette=None):
    def chunk(tag, body):
        return struct.pack(">I", len(body)) + tag + body + struct.pack(">I", zlib.crc32(tag + body) & 0xffffffff)
    raw = b"".join(b"\x00" + r for r in rows)
    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, bit_depth, color_type, 0, 0, 0))
    if palette:
        data += chunk(b"PLTE", palette)
    return data + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def gltf_doc(positions, indices, index_fmt="I", index_ctype=5125, mode=4, uvs=None, extra_nodes=False,
             material=None, hazards=None, uri=None):
    pos = struct.pack("<%df" % len(positions), *positions)
    idx = struct.pack("<%d%s" % (len(indices), index_fmt), *indices)
    pad = (-len(idx)) % 4
    idx += b"\x00" * pad
    bin_ = pos + idx
    views = [{"buffer": 0, "byteOffset": 0, "byteLength": len(pos)},
             {"buffer": 0, "byteOffset": len(pos), "byteLength": len(idx) - pad}]
    n = len(positions) // 3
    xs, ys, zs = positions[0::3], positions[1::3], positions[2::3]
    accessors = [{"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
                  "min": [min(xs), min(ys), min(zs)], "max": [max(xs), max(ys), max(zs)]},
                 {"bufferView": 1, "componentType": index_ctype, "count": len(indices), "type": "SCALAR"}]
    prim = {"attributes": {"POSITION": 0}, "indices": 1, "mode": mode}
    if uvs is not None:
        uv = struct.pack("<%df" % len(uvs), *uvs)
        views.append({"buffer": 0, "byteOffset": len(bin_), "byteLength": len(uv)})
        accessors.append({"bufferView": 2, "componentType": 5126, "count": len(uvs) // 2, "type": "VEC2"})
        bin_ += uv
        prim["attributes"]["TEXCOORD_0"] = 2
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0, "extras": {"class": "floor"}}],
           "meshes": [{"primitives": [prim]}], "accessors": accessors, "bufferViews": views}
    if material is not None:
        doc.update(material)
        prim["material"] = 0
    if extra_nodes:
        doc["nodes"] = [{"children": [1], "translation": [0, 0, -1], "extras": {"class": "wall", "instance": 3}},
                        {"mesh": 0, "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.5, 0, 0, 1]},
                        {"mesh": 0, "rotation": [0, 0.7071068, 0, 0.7071068], "scale": [2, 1, 2]}]
        doc["scenes"][0]["nodes"] = [0, 2]
    if hazards is not None:
        doc["scenes"][0]["extras"] = {"hazards": hazards}
    buffer = {"byteLength": len(bin_)}
    if uri is None:
        buffer["uri"] = "data:application/octet-stream;base64," + base64.b64encode(bin_).decode()
    else:
        buffer["uri"] = uri
    doc["buffers"] = [buffer]
    return doc, bin_


def glb(doc, bin_):
    doc = json.loads(json.dumps(doc))
    del doc["buffers"][0]["uri"]
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * ((-len(js)) % 4)
    b = bin_ + b"\x00" * ((-len(bin_)) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(b), b"BIN\x00") + b
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


def scenes():
    tri = [0, 0, 0, 1, 0, 0, 0, 0, -1]
    quad = [-1, 0, 0, 1, 0, 0, 1, 0, -2, -1, 0, -2]
    docs = {}
    docs["triangle"] = gltf_doc(tri, [0, 1, 2])
    docs["quad_u16"] = gltf_doc(quad, [0, 1, 2, 0, 2, 3], "H", 5123, extra_nodes=True)
    docs["strip_u8"] = gltf_doc(quad, [0, 1, 3, 2], "B", 5121, mode=5)
    tex = png(2, 2, 8, 2, [b"\xff\x00\x00\x00\xff\x00", b"\x00\x00\xff\xff\xff\xff"])
    material = {"materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1],
                                                        "baseColorTexture": {"index": 0}},
                               "extras": {"ir_albedo": 0.5, "specular": False, "transparent": False}}],
                "textures": [{"source": 0, "sampler": 0}],
                "samplers": [{"wrapS": 10497, "wrapT": 33648}],
                "images": [{"uri": "data:image/png;base64," + base64.b64encode(tex).decode()}]}
    hazards = [{"type": "drop_off", "edge": [[-1, 0, -2], [1, 0, -2]], "depth": 0.4},
               {"type": "stairs_up", "edge": [[-1, 0, -3], [1, 0, -3]], "steps": 3, "rise": 0.17, "run": 0.28},
               {"type": "door_open", "posts": [[-0.45, 0, -4], [0.45, 0, -4]], "height": 2.0},
               {"type": "ramp", "edge": [[-1, 0, -5], [1, 0, -5]], "slope_deg": 5.0}]
    docs["textured_hazards"] = gltf_doc(quad, [0, 1, 2, 0, 2, 3], uvs=[0, 0, 1, 0, 1, 1, 0, 1],
                                        material=material, hazards=hazards)
    for name, (doc, bin_) in docs.items():
        out("fuzz_gltf", name + ".gltf", json.dumps(doc, indent=1))
        out("fuzz_glb", name + ".glb", glb(doc, bin_))
    # external buffer and image: parts scene.gltf, buffer.bin, texture.png
    doc, bin_ = gltf_doc(quad, [0, 1, 2, 0, 2, 3], uvs=[0, 0, 1, 0, 1, 1, 0, 1], uri="buffer.bin",
                         material=material)
    doc["images"] = [{"uri": "texture.png"}]
    out("fuzz_gltf", "external_parts", json.dumps(doc).encode() + SEP + bin_ + SEP + tex)


def trajectories():
    suite = os.path.join(HERE, "..", "scenes", "suite")
    for name in ("corridor.traj.json", "drive_turn.traj.json"):
        p = os.path.join(suite, name)
        if os.path.exists(p) and os.path.getsize(p) < 4096:
            out("fuzz_trajectory", name, open(p, "rb").read())
    out("fuzz_trajectory", "turn_cut.json", json.dumps({
        "scene": "s.gltf", "fps": 10,
        "mount": {"height_m": 0.9, "forward_m": 0.3, "pitch_deg": -20, "roll_deg": 2},
        "path": [{"t": 0, "x": 0, "z": 0, "yaw_deg": 0}, {"t": 1, "x": 0, "z": -1, "yaw_deg": 170},
                 {"t": 2.5, "x": 1, "z": -1, "yaw_deg": -170}]}, indent=1))
    out("fuzz_trajectory", "minimal.json", '{"path": [{"t": 0, "x": 0, "z": 0, "yaw_deg": 0}]}')


def pose():
    return {"quaternion_xyzw": [0, 0, 0, 1], "translation": [0, 0, 0]}


def cam(w=4, h=3):
    return {"fx": 5.0, "fy": 5.0, "cx": 1.5, "cy": 1.0, "width": w, "height": h}


def manifests():
    base = {"format": "wheelsight-sequence/1", "program_version": "0.1.0", "sensor": "ideal",
            "sensor_parameters": {"range_max_m": 2.0}, "scene": {"path": "s.gltf", "sha256": "00"},
            "seed": 0, "fps": 10.0, "depth_scale": 5000.0, "disparity_scale": 16.0, "has_ground_truth": False,
            "frame_count": 2, "timestamps": ["0.000000", "0.100000"], "trajectory": None, "extra": {},
            "streams": {"depth": dict(cam(), folder="depth", rig_from_stream=pose()),
                        "rgb": dict(cam(), folder="rgb", rig_from_stream=pose())}}
    out("fuzz_sequence_manifest", "ideal.json", json.dumps(base, indent=1))
    stereo = json.loads(json.dumps(base))
    stereo["sensor"] = "bumblebee2"
    stereo["sensor_parameters"] = {"baseline_m": 0.12}
    right = pose()
    right["translation"] = [0.12, 0, 0]
    stereo["streams"] = {"left": dict(cam(), folder="left", rig_from_stream=pose()),
                         "right": dict(cam(), folder="right", rig_from_stream=right),
                         "disparity": dict(cam(), folder="disparity", rig_from_stream=pose()),
                         "depth": dict(cam(), folder="depth", rig_from_stream=pose())}
    out("fuzz_sequence_manifest", "stereo.json", json.dumps(stereo, indent=1))
    kinect = json.loads(json.dumps(base))
    kinect["sensor"] = "kinect_v1"
    kinect["has_ground_truth"] = True
    kinect["streams"]["raw"] = dict(cam(), folder="raw", rig_from_stream=pose())
    kinect["streams"]["ir"] = dict(cam(), folder="ir", rig_from_stream=pose())
    kinect["frame_count"] = 1
    kinect["timestamps"] = ["1.500000"]
    out("fuzz_sequence_manifest", "kinect.json", json.dumps(kinect))


def tum_lists():
    depth = b"# depth maps\n# timestamp filename\n0.000000 depth/1.png\n0.033000 depth/1.png\n"
    rgb = b"# color images\n0.001000 rgb/1.png\n0.034000 rgb/1.png\n"
    gt = b"# timestamp tx ty tz qx qy qz qw\n0.000000 0 0.9 -0.3 0.984807753 0 0 0.173648178\n"
    acc = b"# timestamp ax ay az\n0.000000 0.000000 9.215237 3.354072\n0.033000 0 9.81 0\n"
    out("fuzz_tum_list", "full", depth + SEP + rgb + SEP + gt + SEP + acc)
    out("fuzz_tum_list", "depth_only", b"1305031102.160407 depth/1.png\n")
    out("fuzz_tum_list", "no_rgb_match", depth + SEP + b"5.0 rgb/1.png\n")


def images():
    gray16 = png(4, 3, 16, 0, [struct.pack(">4H", 0, 5000, 10000, 65535)] * 3)
    out("fuzz_image", "gray16.png", b"\x00" + gray16)
    out("fuzz_image", "rgb8.png", b"\x00" + png(2, 2, 8, 2, [b"\x01\x02\x03\x04\x05\x06"] * 2))
    out("fuzz_image", "rgba8.png", b"\x00" + png(2, 1, 8, 6, [b"\x01\x02\x03\xff\x04\x05\x06\x00"]))
    out("fuzz_image", "palette2.png", b"\x00" + png(4, 2, 2, 3, [b"\x1b", b"\xe4"], palette=b"\x00\x00\x00\x80\x80\x80\xff\xff\xff\x10\x10\x10"))
    out("fuzz_image", "gray1.png", b"\x00" + png(8, 1, 1, 0, [b"\xa5"]))
    out("fuzz_image", "p5_8.pgm", b"\x01" + b"P5\n# comment\n4 2\n255\n" + bytes(range(8)))
    out("fuzz_image", "p5_16.pgm", b"\x01" + b"P5 2 2 65535\n" + struct.pack(">4H", 1, 2, 3, 2047))
    out("fuzz_image", "p6_8.ppm", b"\x02" + b"P6\n2 1\n255\n" + bytes(range(6)))
    out("fuzz_image", "pf_le.pfm", b"\x03" + b"Pf\n2 2\n-1\n" + struct.pack("<4f", 1.0, 2.5, float("nan"), 0.0))
    out("fuzz_image", "PF_be.pfm", b"\x03" + b"PF\n1 1\n1.0\n" + struct.pack(">3f", 0.5, 1.0, 2.0))


def fakenect():
    out("fuzz_fakenect_pgm", "depth_4x3.pgm", b"P5 4 3 65535\n" + struct.pack("<12H", *([2047] * 6 + [600, 700, 800, 900, 1000, 1023])))
    out("fuzz_fakenect_pgm", "depth_1x1.pgm", b"P5 1 1 65535\n" + struct.pack("<H", 512))


def detections():
    plane = {"camera_height_m": 0.9, "inliers": 7000, "normal_in_cam": [0, -0.9396832, -0.3420460],
             "offset_m": 0.9, "pitch_deg": -20.0, "roll_deg": 0.0}
    f0 = {"doors": [], "drop_offs": [], "ego_motion": None, "ground_mask": "ground/m.png", "ground_plane": plane,
          "nearest_obstacle_m": 1.2,
          "obstacles": [{"box": [[-1, 0.02, 1.4], [-0.9, 1.07, 2.2]], "distance_m": 1.4, "in_corridor": True,
                         "nearest": [-0.95, 0.03, 1.4], "pixels": 1870}],
          "stairs_up": [], "timestamp": 0.0, "timing_ms": {"ground_plane": 1.2, "total": 9.5}, "top_down": None}
    f1 = {"doors": [{"segment": [[-0.45, 0, 3], [0.45, 0, 3]], "distance_m": 3.0, "width_m": 0.9, "passable": True}],
          "drop_offs": [{"segment": [[-1, 0, 2], [1, 0, 2]], "distance_m": 2.0, "drop_height_m": 0.4, "score": 0.9,
                         "source": "fused"}],
          "stairs_up": [{"segment": [[-1, 0, 4], [1, 0, 4]], "distance_m": 4.0, "steps": 3, "rise_m": 0.17, "run_m": 0.28}],
          "ego_motion": {"translation_m": [0, 0, 0.1], "rotation_xyzw": [0, 0, 0, 1], "dt_s": 0.1, "method": "icp",
                         "time_to_contact_s": 12.0},
          "ground_plane": None, "nearest_obstacle_m": None, "obstacles": [], "timestamp": 0.1, "timing_ms": {"total": 3.0}}
    lines = json.dumps(f0) + "\n" + json.dumps(f1) + "\n"
    out("fuzz_detections_jsonl", "two_frames", lines)
    summary = {"format": "wheelsight-detections/1", "frame_count": 2, "sensor": "ideal", "stages": ["total"]}
    out("fuzz_detections_jsonl", "with_summary", lines.encode() + SEP + json.dumps(summary).encode())
    out("fuzz_detections_jsonl", "empty_frame", '{"timestamp": 0.5}\n')


if __name__ == "__main__":
    scenes(); trajectories(); manifests(); tum_lists(); images(); fakenect(); detections()
