"""Second launcher (started 23:31 UTC when the load average reached 12): the four scene
settings of launch.toml, with the same sweep() call and arguments run_study makes, while
the first process still runs the reference, so that both finish before 00:30 UTC."""
from pathlib import Path

from vibroseg.campaign import CampaignSpec
from vibroseg.campaign.executor import sweep
from vibroseg.studies.tradeoff import SETTINGS_DIR, load_tradeoff

if __name__ == "__main__":
    spec = load_tradeoff("launch.toml")
    out = Path("study")
    for s in spec.settings:
        if s.kind != "scene":
            continue
        camp = CampaignSpec(k=spec.k, seeds=spec.seeds, workers=2)
        r = sweep(out / SETTINGS_DIR / s.name, camp, spec.scene_of(s), progress=False)
        print(f"{s.name}: {r.summary_line()}", flush=True)
