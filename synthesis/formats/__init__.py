"""graspkb's file formats, each a module with its reader, its writer and its JSON Schema.

* :mod:`.grasp_list` — ``graspkb query --json`` (``"graspkb": "grasp-list"``);
* :mod:`.result` — ``graspkb execute --json`` (``"graspkb": "execution-result"``; its writer
  is :func:`synthesis.execution.result_json`, beside the simulation that fills it);
* :mod:`.frame` — ``graspkb clean --level --transform`` (``"graspkb": "frame"``);
* :mod:`.documents` — what they share: reading JSON, the depth limit, the one-line errors,
  the schema validation and the paths a document names.

The schemas (draft 2020-12) ship in ``graspkb/synthesis/formats/schemas/`` and document
every field; :func:`.documents.validate` checks a document against its schema.
"""
