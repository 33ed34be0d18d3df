#!/usr/bin/env bash
# Writes a seed corpus for the bvh_import target: small BVH texts made here (every channel
# layout the importer knows, End Sites, translation channels below the root, Z up, zero frames,
# CRLF) plus the broken-file corpus of the tests. Never seed with files from ../shared/data.
set -euo pipefail
cd "$(dirname "$0")"
out=corpus/bvh_import
mkdir -p "$out"
cp ../crates/inbetween-io/tests/bvh_broken/*.bvh "$out/"

chain() { # name, root channels, child channels, values line
  printf 'HIERARCHY\nROOT A\n{\n\tOFFSET 0 0 0\n\tCHANNELS %s\n\tJOINT B\n\t{\n\t\tOFFSET 1 2 3\n' "$2"
  if [ -n "$3" ]; then printf '\t\tCHANNELS %s\n' "$3"; fi
  printf '\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 0.5 0\n\t\t}\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n%s\n%s\n' "$4" "$4"
}
chain zxy "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" "3 Zrotation Xrotation Yrotation" "0 1 2 10 20 30 40 50 60" > "$out/seed_zxy.bvh"
chain zyx "6 Xposition Yposition Zposition Zrotation Yrotation Xrotation" "2 Zrotation Yrotation" "0 1 2 10 20 30 40 50" > "$out/seed_zyx.bvh"
chain xyz "4 Xposition Yposition Zposition Xrotation" "1 Yrotation" "0 1 2 90 -90" > "$out/seed_xyz.bvh"
chain pos "3 Yposition Xrotation Zrotation" "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" "1 2 3 4 5 6 7 8 9" > "$out/seed_pos.bvh"
chain none "1 Zrotation" "" "179.999" > "$out/seed_none.bvh"

cat > "$out/seed_person.bvh" <<'BVH'
HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 30 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Head
    {
      OFFSET 0 30 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 20 0
      }
    }
    JOINT LeftArm
    {
      OFFSET 20 25 0
      CHANNELS 3 Zrotation Xrotation Yrotation
    }
    JOINT RightArm
    {
      OFFSET -20 25 0
      CHANNELS 3 Zrotation Xrotation Yrotation
    }
  }
  JOINT LeftUpLeg
  {
    OFFSET 10 -5 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT LeftFoot
    {
      OFFSET 0 -85 0
    }
  }
  JOINT RightUpLeg
  {
    OFFSET -10 -5 0
    JOINT RightFoot
    {
      OFFSET 0 -85 0
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0 0 0 0 0 0 90 0 0 -90 0 0 0
1 90 2 5 -3 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16
2 91 4 -45 90 0 1e-3 -2.5e2 .5 0 0 0 0 0 0 0 0 0 0 0 0
BVH
# Z up, CRLF, tabs and odd spacing in the header.
sed -e 's/OFFSET 0 30 0/OFFSET 0 0 30/; s/OFFSET 0 -85 0/OFFSET 0 0 -85/' -e 's/$/\r/' \
  -e 's/^Frames: 3/Frames:3/; s/^Frame Time: /Frame   Time :\t/' "$out/seed_person.bvh" > "$out/seed_person_zup_crlf.bvh"
# Zero frames: the rest pose decides.
sed -n '1,/^Frames/p' "$out/seed_person.bvh" | sed 's/Frames: 3/Frames: 0/' > "$out/seed_person_rest.bvh"
printf 'Frame Time: 0.01\n' >> "$out/seed_person_rest.bvh"
echo "seeded $(ls "$out" | wc -l) files in fuzz/$out"

# The asf_import target: an ASF, a NUL byte, then an AMC (small pairs made here).
asf_out=corpus/asf_import
mkdir -p "$asf_out"
asf=':units\n  length 0.45\n  angle deg\n:root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n:bonedata\n  begin\n    name lfemur\n    direction 0.34 -0.94 0\n    length 7.5\n    axis 0 0 20 XYZ\n    dof rx ry rz\n    limits (-160 20)\n           (-70 70) (-60 70)\n  end\n  begin\n    name ltibia\n    direction 0.34 -0.94 0\n    length 7\n    axis 0 0 20 XYZ\n    dof rx\n  end\n:hierarchy\n  begin\n    root lfemur\n    lfemur ltibia\n  end\n'
amc=':FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 16 -30 -2 -9 -3\nlfemur -28 -1 -20\nltibia 22\n2\nroot 1 16.5 -29 -2 -9 -3\nlfemur -27 -1 -19\nltibia 21\n'
printf "$asf"'\0'"$amc" > "$asf_out/seed_leg"
printf "$asf"'\0' > "$asf_out/seed_leg_rest"
printf "$(printf "$asf" | sed 's/angle deg/angle rad/')"'\0'":RADIANS\n0\nroot 0 1 2 0.1 0.2 0.3\nlfemur 0.5 0 0\nltibia 1\n" > "$asf_out/seed_leg_rad"
echo "seeded $(ls "$asf_out" | wc -l) files in fuzz/$asf_out"
