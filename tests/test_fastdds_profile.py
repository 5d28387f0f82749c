"""config/fastdds_profiles.xml: Fast DDS parses it, and biped-walk hands it to every node."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from biped_bringup.paths import FASTDDS_PROFILES_ENV, fastdds_profiles, with_fastdds_profiles

REPO = Path(__file__).resolve().parent.parent

_PUBLISH = '''
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('profile_check')
pub = node.create_publisher(String, '/profile_check', 10)
pub.publish(String(data='x'))
node.destroy_node()
rclpy.shutdown()
print('published')
'''


def _publish_with(env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-c', _PUBLISH], env=env, capture_output=True,
                          text=True, timeout=60)


def test_fast_dds_parses_the_profile_without_an_error(ros_env, tmp_path):
    assert fastdds_profiles() == REPO / 'config' / 'fastdds_profiles.xml'
    res = _publish_with({**ros_env, FASTDDS_PROFILES_ENV: str(fastdds_profiles())})
    out = res.stdout + res.stderr          # (Fast DDS logs its errors to stdout)
    assert res.returncode == 0 and 'published' in res.stdout, out
    assert 'XMLPARSER' not in out and 'Error' not in out, out
    # (and the check can fail: a broken copy of the profile is reported)
    broken = tmp_path / 'broken.xml'
    broken.write_text(fastdds_profiles().read_text().replace('<sec>0</sec>', '<sec>x</sec>'))
    res = _publish_with({**ros_env, FASTDDS_PROFILES_ENV: str(broken)})
    assert 'XMLPARSER' in res.stdout + res.stderr


def test_launchers_set_the_profile_unless_the_user_did():
    assert with_fastdds_profiles({})[FASTDDS_PROFILES_ENV] == str(fastdds_profiles())
    mine = {FASTDDS_PROFILES_ENV: '/etc/my_profiles.xml'}
    assert with_fastdds_profiles(mine) == mine
