"""The shipped RViz config shows what the suite publishes: the world frame, /tf and the markers topic of
the contract (a renamed topic or frame would leave RViz empty)."""

import yaml

from uav_payload_core.config import PROJECT_CONFIG_DIR
from uav_payload_core.contract import MARKERS, TF, WORLD_FRAME


def test_the_rviz_config_draws_the_contracts_markers_and_tf_in_the_world_frame():
    config = yaml.safe_load((PROJECT_CONFIG_DIR / 'uav_payload.rviz').read_text())
    manager = config['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == WORLD_FRAME
    displays = {d['Class']: d for d in manager['Displays']}
    assert displays['rviz_default_plugins/MarkerArray']['Topic']['Value'] == '/' + MARKERS.name
    assert TF.name == '/tf' and displays['rviz_default_plugins/TF']['Enabled']
    assert manager['Views']['Current']['Target Frame'] == WORLD_FRAME
