<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="standard_pinch_opened preshape">
  <Digit6 iState="1" iVelocity="297" iStartTime="0" iSendTime="1296"/>
</Pregrasp>
