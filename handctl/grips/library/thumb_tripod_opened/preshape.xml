<?xml version="1.0" encoding="utf-8"?>
<Pregrasp version="1" name="thumb_tripod_opened preshape">
  <Digit1 iState="1" iVelocity="297" iStartTime="0" iSendTime="495"/>
  <Digit6 iState="1" iVelocity="297" iStartTime="0" iSendTime="1296"/>
</Pregrasp>
