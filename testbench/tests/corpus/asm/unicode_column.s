  addi $1, $0, 1 // é
  addi $é, $0, 1
 halt
