  ldctx $1,0,0,0,4096
 halt
