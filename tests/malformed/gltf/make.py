#!/usr/bin/env python3
"""Writes the tiny malformed glTF/GLB files beside this script (run: python3 make.py).

Each starts from one valid skinned triangle (3 vertices, 2 joints) and breaks one thing.
`valid_triangle.gltf` / `valid_triangle.glb` are the unbroken originals.
"""
import base64, copy, json, math, os, struct

HERE = os.path.dirname(os.path.abspath(__file__))

def f32(*v): return struct.pack('<%df' % len(v), *v)
def u16(*v): return struct.pack('<%dH' % len(v), *v)

def parts(positions=None, indices=(0, 1, 2), joints=None, weights=None):
    positions = positions or [0, 0, 0, 1, 0, 0, 0, 1, 0]
    joints = joints or [0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0]
    weights = weights or [1, 0, 0, 0] * 3
    ibm = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1,
           1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -1, 0, 1]
    chunks = [f32(*positions), u16(*indices) + b'\0\0', u16(*joints), f32(*weights), f32(*ibm)]
    views, blob = [], b''
    for c in chunks:
        views.append({'buffer': 0, 'byteOffset': len(blob), 'byteLength': len(c)})
        blob += c
    n = len(positions) // 3
    accessors = [
        {'bufferView': 0, 'componentType': 5126, 'count': n, 'type': 'VEC3',
         'min': [0, 0, 0], 'max': [1, 1, 0]},
        {'bufferView': 1, 'componentType': 5123, 'count': len(indices), 'type': 'SCALAR'},
        {'bufferView': 2, 'componentType': 5123, 'count': len(joints) // 4, 'type': 'VEC4'},
        {'bufferView': 3, 'componentType': 5126, 'count': len(weights) // 4, 'type': 'VEC4'},
        {'bufferView': 4, 'componentType': 5126, 'count': 2, 'type': 'MAT4'},
    ]
    doc = {
        'asset': {'version': '2.0', 'generator': 'choreo tests/malformed/gltf/make.py'},
        'scene': 0, 'scenes': [{'nodes': [0, 1]}],
        'nodes': [
            {'name': 'tri', 'mesh': 0, 'skin': 0},
            {'name': 'root', 'children': [2]},
            {'name': 'tip', 'translation': [0, 1, 0]},
        ],
        'meshes': [{'primitives': [{'attributes': {'POSITION': 0, 'JOINTS_0': 2, 'WEIGHTS_0': 3},
                                    'indices': 1}]}],
        'skins': [{'joints': [1, 2], 'inverseBindMatrices': 4}],
        'accessors': accessors, 'bufferViews': views,
        'buffers': [{'byteLength': len(blob)}],
    }
    return doc, blob

def write_gltf(name, doc, blob, declared=None):
    doc = copy.deepcopy(doc)
    doc['buffers'][0]['uri'] = 'data:application/octet-stream;base64,' + base64.b64encode(blob).decode()
    if declared is not None:
        doc['buffers'][0]['byteLength'] = declared
    with open(os.path.join(HERE, name), 'w') as f:
        json.dump(doc, f, indent=1)

def glb_bytes(doc, blob, version=2):
    js = json.dumps(doc, separators=(',', ':')).encode()
    js += b' ' * ((-len(js)) % 4)
    blob += b'\0' * ((-len(blob)) % 4)
    total = 12 + 8 + len(js) + 8 + len(blob)
    return (struct.pack('<4sII', b'glTF', version, total) + struct.pack('<I4s', len(js), b'JSON') + js
            + struct.pack('<I4s', len(blob), b'BIN\0') + blob)

def write(name, data):
    with open(os.path.join(HERE, name), 'wb') as f:
        f.write(data)

doc, blob = parts()
write_gltf('valid_triangle.gltf', doc, blob)
glb = glb_bytes(doc, blob)
write('valid_triangle.glb', glb)

write('truncated.glb', glb[:len(glb) // 2])
write('header_only.glb', glb[:8])
write('empty.glb', b'')
write('bad_magic.glb', b'glTX' + glb[4:])
write('bad_version.glb', glb_bytes(doc, blob, version=1))
overrun = bytearray(glb)
struct.pack_into('<I', overrun, 12, len(glb))  # JSON chunk claims the whole file
write('chunk_overrun.glb', bytes(overrun))
write('json_garbage.gltf', b'{"asset": {"version": "2.0"}, "nodes": [ {"mesh": ] }')
write('not_utf8.gltf', b'{"asset": {"version": "2.0\xff\xfe"}}')

d, b = parts(indices=(0, 1, 5))
write_gltf('index_out_of_range.gltf', d, b)
d, b = parts(joints=[0, 0, 0, 0, 7, 0, 0, 0, 1, 0, 0, 0])
write_gltf('joint_out_of_range.gltf', d, b)
d, b = parts(positions=[0, 0, 0, float('nan'), 0, 0, 0, 1, 0])
write_gltf('nan_position.gltf', d, b)
d, b = parts(weights=[1, 0, 0, 0] * 2)
write_gltf('weights_count_mismatch.gltf', d, b)
d, b = parts()
write_gltf('buffer_too_short.gltf', d, b, declared=len(b) + 64)
d, b = parts()
d['bufferViews'][0]['byteLength'] = 4096
d['buffers'][0]['byteLength'] = len(b)
write_gltf('view_past_buffer.gltf', d, b)
d, b = parts()
d['accessors'][0]['count'] = 1000
write_gltf('accessor_past_view.gltf', d, b)
d, b = parts()
del d['nodes'][0]['skin']
write_gltf('missing_skin.gltf', d, b)
d, b = parts()
d['nodes'][2]['children'] = [1]
write_gltf('node_cycle.gltf', d, b)
d, b = parts()
d['nodes'][0]['children'] = [2]
write_gltf('two_parents.gltf', d, b)
d, b = parts()
d['scene'] = 3
write_gltf('unresolved_scene.gltf', d, b)
d, b = parts()
d['nodes'][2]['scale'] = [2, 2, 2]
write_gltf('joint_scale.gltf', d, b)
d, b = parts()
d['meshes'][0]['primitives'][0]['attributes']['POSITION'] = 9
write_gltf('dangling_accessor.gltf', d, b)
print('wrote', len([f for f in os.listdir(HERE) if f.endswith(('.gltf', '.glb'))]), 'files')
