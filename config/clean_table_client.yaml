# Defaults of the clean_table_client node (cleanbot_dirt): one clean_table goal, then exit.
/**:
  ros__parameters:
    classes: 0            # 0: the cleaner's parameter
    clustering: ""        # "": the cleaner's parameter
    policy: learned
    alpha: -1.0           # negative: the cleaner's parameter
    reuse_learned: false
    action: /clean_table
    server_timeout_s: 60.0
    result_file: ""
