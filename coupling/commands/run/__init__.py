"""``pneumact run``, the main job: the click command (:mod:`.command`), the pipeline of every stage
with run.json (:mod:`.pipeline`) and the stages only the main job runs (:mod:`.closing_stage`,
:mod:`.band_stage`)."""
