#!/usr/bin/python3
"""people_msgs/People for plain clients, generated from the standard definition with genpy (as a tracker built
against people_msgs would have it); as a script: subscribe /people as raw bytes and print its type, md5sum and
first message decoded."""

import json
import sys
import time
from pathlib import Path

import genmsg
import genmsg.msg_loader
import genpy.generator
import geometry_msgs.msg
import std_msgs.msg

PERSON = """string              name
geometry_msgs/Point position
geometry_msgs/Point velocity
float64             reliability
string[]            tagnames
string[]            tags
"""
PEOPLE = "Header header\npeople_msgs/Person[] people\n"
_classes = {}


def _generate():
    if _classes:
        return _classes
    ctx = genmsg.MsgContext.create_default()
    for cls in (std_msgs.msg.Header, geometry_msgs.msg.Point):
        ctx.register(cls._type, genmsg.msg_loader.load_msg_from_string(ctx, cls._full_text, cls._type))
    import types
    pkg = types.ModuleType("people_msgs")
    msg = types.ModuleType("people_msgs.msg")
    pkg.msg = msg
    sys.modules["people_msgs"], sys.modules["people_msgs.msg"] = pkg, msg
    for name, text in (("Person", PERSON), ("People", PEOPLE)):
        spec = genmsg.msg_loader.load_msg_from_string(ctx, text, "people_msgs/" + name)
        ctx.register(spec.full_name, spec)
        namespace = {}
        exec("\n".join(genpy.generator.msg_generator(ctx, spec, {})), namespace)
        setattr(msg, name, namespace[name])
        _classes[name] = namespace[name]
    return _classes


def people_message(stamp=None, people=()):
    """The People class (no arguments) or a People message of (name, (x, y), (vx, vy)) tuples."""
    classes = _generate()
    if stamp is None:
        return classes["People"]
    out = classes["People"]()
    out.header.stamp, out.header.frame_id = stamp, "odom"
    for name, (x, y), (vx, vy) in people:
        p = classes["Person"](name=name, reliability=1.0)
        p.position.x, p.position.y, p.velocity.x, p.velocity.y = x, y, vx, vy
        out.people.append(p)
    return out


if __name__ == "__main__":
    import rospy

    rospy.init_node("people_probe", anonymous=True)
    got = []
    rospy.Subscriber("/people", rospy.AnyMsg, got.append, queue_size=5)
    deadline = time.time() + float(sys.argv[1] if len(sys.argv) > 1 else 60)
    while not got and time.time() < deadline:
        time.sleep(0.05)
    if not got:
        raise SystemExit("no /people message")
    raw = got[0]
    header = raw._connection_header
    decoded = people_message()()
    decoded.deserialize(raw._buff)
    print(json.dumps({"type": header["type"], "md5sum": header["md5sum"], "generated_md5": people_message()._md5sum,
                      "names": [p.name for p in decoded.people], "frame": decoded.header.frame_id,
                      "file": Path(__file__).name}))
