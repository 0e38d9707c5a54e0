#!/usr/bin/env python3
"""Writes the tiny hand-made malformed BVH/ASF/AMC corpus (no CMU data). Run from this folder."""

BVH = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT Chest
\t{
\t\tOFFSET 0 5 0
\t\tCHANNELS 3 Zrotation Yrotation Xrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 3 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.0083333
0 10 0 0 0 0 5 0 0
0 10 0 1 2 3 6 0 0
"""

ASF = """# tiny hand-made skeleton
:version 1.10
:name tiny
:units
  mass 1.0
  length 0.45
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name spine
     direction 0 1 0
     length 2
     axis 0 0 0  XYZ
    dof rx ry rz
    limits (-30.0 30.0)
           (-30.0 30.0)
           (-inf inf)
  end
  begin
     id 2
     name head
     direction 0 1 0
     length 1
     axis 0 0 90  XYZ
    dof rx
    limits (-10.0 10.0)
  end
:hierarchy
  begin
    root spine
    spine head
  end
"""

AMC = """:FULLY-SPECIFIED
:DEGREES
1
root 0 10 0 0 0 0
spine 1 2 3
head 4
2
root 0 10 0 5 0 0
spine 1 2 3
head 5
"""


def write(name, text):
    data = text if isinstance(text, bytes) else text.encode()
    with open(name, "wb") as f:
        f.write(data)


write("valid.bvh", BVH)
write("valid_crlf.bvh", BVH.replace("\n", "\r\n"))
write("empty.bvh", "")
write("whitespace_only.bvh", " \n\t\n")
write("truncated_header.bvh", BVH[: BVH.index("\t\tEnd Site")])
write("truncated_motion.bvh", BVH[:-6])
write("missing_motion.bvh", BVH[: BVH.index("MOTION")])
write("channel_count_7.bvh", BVH.replace("CHANNELS 3 Zrotation Yrotation Xrotation",
                                         "CHANNELS 7 Zrotation Yrotation Xrotation"))
write("unknown_channel.bvh", BVH.replace("CHANNELS 3 Zrotation Yrotation", "CHANNELS 3 Zrotation Wrotation"))
write("duplicate_channel.bvh", BVH.replace("CHANNELS 3 Zrotation Yrotation", "CHANNELS 3 Zrotation Zrotation"))
write("missing_brace.bvh", BVH.replace("JOINT Chest\n\t{", "JOINT Chest\n"))
write("duplicate_joint.bvh", BVH.replace("JOINT Chest", "JOINT Hips"))
write("nan_value.bvh", BVH.replace("0 10 0 1 2 3 6 0 0", "0 10 0 1 nan 3 6 0 0"))
write("huge_value.bvh", BVH.replace("0 10 0 1 2 3 6 0 0", "0 10 0 1 2 1e400 6 0 0"))
write("huge_offset.bvh", BVH.replace("OFFSET 0 5 0", "OFFSET 0 5e15 0"))
write("too_many_values.bvh", BVH.replace("0 10 0 1 2 3 6 0 0", "0 10 0 1 2 3 6 0 0 7"))
write("too_few_values.bvh", BVH.replace("0 10 0 0 0 0 5 0 0", "0 10 0 0 0 0 5 0"))
write("zero_frame_time.bvh", BVH.replace("Frame Time: 0.0083333", "Frame Time: 0"))
write("bad_number.bvh", BVH.replace("OFFSET 0 3 0", "OFFSET 0 3x 0"))
write("bad_utf8.bvh", BVH.encode().replace(b"JOINT Chest", b"JOINT Ch\xffest"))

write("valid.asf", ASF)
write("valid.amc", AMC)
write("bad_dof.asf", ASF.replace("dof rx ry rz", "dof rx rw rz"))
write("missing_hierarchy.asf", ASF[: ASF.index(":hierarchy")])
write("unknown_bone_hierarchy.asf", ASF.replace("spine head\n", "spine neck\n"))
write("unterminated_bone.asf", ASF.replace("    limits (-10.0 10.0)\n  end\n", "    limits (-10.0 10.0)\n"))
write("bad_utf8.asf", ASF.encode().replace(b"name tiny", b"name t\xc3\x28iny"))
write("empty.amc", "")
write("missing_bone_value.amc", AMC.replace("spine 1 2 3\nhead 5", "spine 1 2\nhead 5"))
write("missing_bone.amc", AMC.replace("spine 1 2 3\nhead 5\n", "spine 1 2 3\n"))
write("unknown_bone.amc", AMC.replace("head 4", "neck 4"))
write("nan_value.amc", AMC.replace("head 4", "head NaN"))
write("huge_value.amc", AMC.replace("head 4", "head 1e300"))
write("no_frame_number.amc", AMC.replace(":DEGREES\n1\n", ":DEGREES\n"))
